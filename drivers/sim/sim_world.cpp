// SimWorld's scenes: the textured planes and boxes of every scenario (AddScenePlanes, one
// function per scene), the seeded multi-scale texture and its mip pyramid (BuildTexture),
// the landmarks spread over the textured planes (BuildLandmarks), and what a stereo pair
// sees of them (Observe, with occlusion by every plane). Build allocates everything the
// world and its renderer use; after it nothing is allocated. The trajectories are in
// sim_trajectory.cpp, the renderer in sim_render.cpp, the hallway's scene and path in
// sim_hallway.cpp.
#include "drivers/sim/sim_world.hpp"

#include <cmath>
#include <cstring>

#include "drivers/sim/sim_world_internal.hpp"

namespace swba::drivers {
namespace {

using sim_detail::kPi;

// splitmix64: a tiny, well-mixed, seedable generator (deterministic on every platform).
struct Rng {
  std::uint64_t state;
  std::uint64_t Next() noexcept {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform(double lo, double hi) noexcept {
    return lo + (hi - lo) * static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0);
  }
  int Int(int lo, int hi_exclusive) noexcept {
    return lo + static_cast<int>(Next() % static_cast<std::uint64_t>(hi_exclusive - lo));
  }
};

}  // namespace

const char* SimScenarioName(SimScenario scenario) noexcept {
  switch (scenario) {
    case SimScenario::kCorridorLoop: return "corridor_loop";
    case SimScenario::kOutdoorDrive: return "outdoor_drive";
    case SimScenario::kAggressiveRotation: return "aggressive_rotation";
    case SimScenario::kPureRotation: return "pure_rotation";
    case SimScenario::kTextureless: return "textureless";
    case SimScenario::kStandingStill: return "standing_still";
    case SimScenario::kLeaveView: return "leave_view";
    case SimScenario::kSpin180: return "spin_180";
    case SimScenario::kTextureRich: return "texture_rich";
    case SimScenario::kHallway: return "hallway";
  }
  return "unknown";
}

void SimWorld::AddPlane(const SimPlane& plane) noexcept {
  SimPlane p = plane;
  // Different texture offsets per plane so no two surfaces look alike.
  const std::uint64_t h = (planes_.size() + 1) * 0x9e3779b97f4a7c15ull;
  p.offset_s = static_cast<float>((h >> 20) % static_cast<std::uint64_t>(kTextureSize));
  p.offset_t = static_cast<float>((h >> 40) % static_cast<std::uint64_t>(kTextureSize));
  (void)planes_.push_back(p);
}

void SimWorld::AddBox(const Eigen::Vector3d& lo, const Eigen::Vector3d& size, float albedo,
                      bool top, float texels_per_m) noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  SimPlane p;
  p.albedo = albedo;
  p.texels_per_m = texels_per_m;
  p.origin = lo; p.axis_s = ex; p.axis_t = ez; p.extent_s = size.x(); p.extent_t = size.z();
  AddPlane(p);
  p.origin = lo + ey * size.y();
  AddPlane(p);
  p.origin = lo; p.axis_s = ey; p.extent_s = size.y();
  AddPlane(p);
  p.origin = lo + ex * size.x();
  AddPlane(p);
  if (top) {
    p.origin = lo + ez * size.z(); p.axis_s = ex; p.axis_t = ey; p.extent_s = size.x(); p.extent_t = size.y();
    AddPlane(p);
  }
}

void SimWorld::AddWall(const Eigen::Vector3d& origin, const Eigen::Vector3d& s, double ls, const Eigen::Vector3d& t,
                       double lt, float albedo, bool textured, float tpm) noexcept {
  SimPlane p;
  p.origin = origin; p.axis_s = s; p.extent_s = ls; p.axis_t = t; p.extent_t = lt;
  p.albedo = albedo; p.textured = textured; p.texels_per_m = tpm;
  AddPlane(p);
}

// corridor_loop: the walls on both sides of the loop, floor, ceiling, six boxes.
void SimWorld::AddCorridorLoop() noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  const double h = 2.6;
  AddWall({-1, -1, 0}, ex, 18, ez, h, 1.0f, true, 100);
  AddWall({17, -1, 0}, ey, 12, ez, h, 0.9f, true, 100);
  AddWall({-1, 11, 0}, ex, 18, ez, h, 1.0f, true, 100);
  AddWall({-1, -1, 0}, ey, 12, ez, h, 0.9f, true, 100);
  AddWall({1, 1, 0}, ex, 14, ez, h, 0.85f, true, 100);
  AddWall({15, 1, 0}, ey, 8, ez, h, 0.95f, true, 100);
  AddWall({1, 9, 0}, ex, 14, ez, h, 0.85f, true, 100);
  AddWall({1, 1, 0}, ey, 8, ez, h, 0.95f, true, 100);
  AddWall({-1, -1, 0}, ex, 18, ey, 12, 0.7f, true, 60);
  AddWall({-1, -1, h}, ex, 18, ey, 12, 0.6f, true, 60);
  const double boxes[6][2] = {{4, -0.95}, {11, -0.95}, {16.5, 3}, {12, 10.5}, {5, 10.5}, {-0.95, 6}};
  for (const auto& b : boxes) AddBox({b[0], b[1], 0}, {0.45, 0.45, 1.1}, 0.8f, true, 100.0f);
}

// outdoor_drive: the road, random buildings on both sides, far backdrops.
void SimWorld::AddOutdoorDrive(std::uint64_t seed) noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  Rng rng{seed ^ 0x5157u};
  AddWall({-50, -80, 0}, ex, 700, ey, 160, 0.75f, true, 20);
  for (int side = -1; side <= 1; side += 2) {
    for (double x = -10; x < 560; x += rng.Uniform(14, 24)) {
      const double sx = rng.Uniform(6, 14), sy = rng.Uniform(5, 10), sz = rng.Uniform(4, 18);
      const double y0 = side > 0 ? rng.Uniform(9, 16) : -rng.Uniform(9, 16) - sy;
      AddBox({x, y0, 0}, {sx, sy, sz}, static_cast<float>(rng.Uniform(0.6, 1.0)), false, 15.0f);
    }
  }
  AddWall({1500, -1500, 0}, ey, 3000, ez, 400, 0.9f, true, 0.5f);
  AddWall({-200, 800, 0}, ex, 1800, ez, 300, 0.8f, true, 0.5f);
  AddWall({-200, -800, 0}, ex, 1800, ez, 300, 0.8f, true, 0.5f);
}

// The room of aggressive_rotation, pure_rotation, standing_still and spin_180: walls,
// floor, ceiling and five random boxes.
void SimWorld::AddRoom(std::uint64_t seed) noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  Rng rng{seed ^ 0x5157u};
  AddWall({-5, -4, 0}, ex, 10, ez, 3, 1.0f, true, 100);
  AddWall({-5, 4, 0}, ex, 10, ez, 3, 0.9f, true, 100);
  AddWall({-5, -4, 0}, ey, 8, ez, 3, 0.95f, true, 100);
  AddWall({5, -4, 0}, ey, 8, ez, 3, 0.85f, true, 100);
  AddWall({-5, -4, 0}, ex, 10, ey, 8, 0.7f, true, 60);
  AddWall({-5, -4, 3}, ex, 10, ey, 8, 0.6f, true, 60);
  for (int i = 0; i < 5; ++i) {
    const double a = 2.0 * kPi * i / 5.0 + rng.Uniform(-0.3, 0.3);
    const double r = rng.Uniform(1.8, 3.2);
    const double s = rng.Uniform(0.5, 1.1);
    AddBox({r * std::cos(a) - s / 2, r * std::sin(a) - s / 2, 0}, {s, s, rng.Uniform(0.6, 1.6)},
           0.8f, true, 100.0f);
  }
}

// textureless: a straight corridor in three 20 m stretches, the middle one blank.
void SimWorld::AddTexturelessCorridor() noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  const double h = 2.6;
  const double seg[3][2] = {{0, 20}, {20, 40}, {40, 60}};
  for (int i = 0; i < 3; ++i) {
    const bool textured = i != 1;
    const double x0 = seg[i][0], len = seg[i][1] - seg[i][0];
    AddWall({x0, -1, 0}, ex, len, ez, h, 0.95f, textured, 100);
    AddWall({x0, 1, 0}, ex, len, ez, h, 0.9f, textured, 100);
    AddWall({x0, -1, 0}, ex, len, ey, 2, 0.7f, textured, 60);
    AddWall({x0, -1, h}, ex, len, ey, 2, 0.6f, textured, 60);
  }
  AddWall({0, -1, 0}, ey, 2, ez, h, 1.0f, true, 100);
  AddWall({60, -1, 0}, ey, 2, ez, h, 1.0f, true, 100);
}

// leave_view: an open courtyard with four boxes.
void SimWorld::AddCourtyard() noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  // A 16 m x 16 m courtyard open to the sky: walls 3 m tall, so from the centre at
  // 1.5 m their tops are 11 degrees above the horizon, far below the tilted view.
  const double h = 3.0;
  AddWall({-8, -8, 0}, ex, 16, ez, h, 1.0f, true, 100);
  AddWall({-8, 8, 0}, ex, 16, ez, h, 0.9f, true, 100);
  AddWall({-8, -8, 0}, ey, 16, ez, h, 0.95f, true, 100);
  AddWall({8, -8, 0}, ey, 16, ez, h, 0.85f, true, 100);
  AddWall({-8, -8, 0}, ex, 16, ey, 16, 0.7f, true, 60);
  for (int i = 0; i < 4; ++i) {
    const double a = 2.0 * kPi * (i + 0.5) / 4.0;
    AddBox({4.5 * std::cos(a) - 0.4, 4.5 * std::sin(a) - 0.4, 0}, {0.8, 0.8, 1.2}, 0.8f, true, 100.0f);
  }
}

// texture_rich: a dense far wall behind a row of slats.
void SimWorld::AddSlats(std::uint64_t seed) noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  Rng rng{seed ^ 0x5157u};
  // Looking sideways through a dense row of textured slats (0.12 m every 0.6 m, 1 m
  // away) at a densely textured wall 12 m away, driven past at 1.5 m/s. The far wall
  // barely moves in the image (median parallax stays low, keyframes are not forced by
  // it) while the slats sweep over it at 34 px per frame, hiding and revealing its
  // corners: every revealed corner is a new track and a new landmark, several hundred
  // per second, far more than the pool holds (it runs full, eviction applies).
  const double len = 90.0;
  AddWall({-5, 12, 0}, ex, len, ez, 9, 1.0f, true, 40);
  AddWall({-5, -1, 0}, ex, len, ez, 9, 0.9f, true, 100);
  AddWall({-5, -1, 0}, ex, len, ey, 13, 0.75f, true, 100);
  for (double x = -3.0; x < len - 6.0; x += 0.6) {
    AddWall({x, 1.0, 0}, ex, 0.12, ez, 2.6, static_cast<float>(rng.Uniform(0.7, 1.0)), true, 300);
  }
}

void SimWorld::AddScenePlanes(SimScenario scenario, std::uint64_t seed) noexcept {
  switch (scenario) {
    case SimScenario::kCorridorLoop: AddCorridorLoop(); break;
    case SimScenario::kOutdoorDrive: AddOutdoorDrive(seed); break;
    case SimScenario::kAggressiveRotation:
    case SimScenario::kPureRotation:
    case SimScenario::kStandingStill:
    case SimScenario::kSpin180: AddRoom(seed); break;
    case SimScenario::kTextureless: AddTexturelessCorridor(); break;
    case SimScenario::kLeaveView: AddCourtyard(); break;
    case SimScenario::kTextureRich: AddSlats(seed); break;
    case SimScenario::kHallway: AddHallway(); break;
  }
}

Status SimWorld::AllocateRenderScratch() noexcept {
  const std::size_t w = static_cast<std::size_t>(calibration_.width);
  SWBA_RETURN_IF_ERROR(depth_.Allocate(w));
  SWBA_RETURN_IF_ERROR(tex_s_.Allocate(w));
  SWBA_RETURN_IF_ERROR(tex_t_.Allocate(w));
  SWBA_RETURN_IF_ERROR(denom_.Allocate(w));
  SWBA_RETURN_IF_ERROR(plane_id_.Allocate(w));
  SWBA_RETURN_IF_ERROR(x_of_u_.Allocate(w));
  for (std::size_t u = 0; u < w; ++u) {
    x_of_u_[u] = static_cast<float>((static_cast<double>(u) - calibration_.cx) / calibration_.fx);
  }
  return Status::Ok();
}

Status SimWorld::Build(SimScenario scenario, std::uint64_t seed,
                       const StereoRigCalibration& calibration) noexcept {
  if (calibration.width <= 0 || calibration.height <= 0 || calibration.width > 4096 ||
      calibration.height > 4096) {
    return Status(StatusCode::kInvalidArgument, "sim image size out of range", "width");
  }
  if (!(calibration.fx > 0.0) || !(calibration.fy > 0.0) || !(calibration.baseline_m > 0.0)) {
    return Status(StatusCode::kInvalidArgument, "focal lengths and baseline must be positive", "fx");
  }
  scenario_ = scenario;
  calibration_ = calibration;
  planes_.clear();
  AddScenePlanes(scenario, seed);
  SWBA_RETURN_IF_ERROR(AllocateRenderScratch());
  std::size_t total = 0;
  for (int l = 0; l < kMipLevels; ++l) {
    level_offset_[l] = total;
    const std::size_t n = static_cast<std::size_t>(kTextureSize >> l);
    total += n * n;
  }
  SWBA_RETURN_IF_ERROR(texture_.Allocate(total));
  BuildTexture(seed);
  SWBA_RETURN_IF_ERROR(landmarks_.Allocate(kMaxLandmarks));
  BuildLandmarks(seed);
  return Status::Ok();
}

void SimWorld::BuildTexture(std::uint64_t seed) noexcept {
  Rng rng{seed * 0x2545f4914f6cdd1dull + 1};
  const int n = kTextureSize;
  const int mask = n - 1;
  std::uint8_t* base = texture_.data();
  std::memset(base, 128, static_cast<std::size_t>(n) * static_cast<std::size_t>(n));
  // Rectangles from large to small, each scale covering about a third of the area: corners
  // at every scale, nothing periodic below the 1024-texel tile.
  for (int scale = 256; scale >= 3; scale /= 2) {
    const double coverage = scale >= 32 ? 0.35 : 0.18;
    const long count = static_cast<long>(coverage * n * n / (static_cast<double>(scale) * scale));
    for (long k = 0; k < count; ++k) {
      const int x0 = rng.Int(0, n), y0 = rng.Int(0, n);
      const int w = rng.Int(scale, 2 * scale), h = rng.Int(scale, 2 * scale);
      const std::uint8_t value = static_cast<std::uint8_t>(rng.Int(25, 231));
      for (int y = y0; y < y0 + h; ++y) {
        std::uint8_t* row = base + static_cast<std::size_t>(y & mask) * static_cast<std::size_t>(n);
        for (int x = x0; x < x0 + w; ++x) row[x & mask] = value;
      }
    }
  }
  for (int l = 1; l < kMipLevels; ++l) {
    const int m = n >> l;
    const std::uint8_t* src = base + level_offset_[l - 1];
    std::uint8_t* dst = base + level_offset_[l];
    for (int y = 0; y < m; ++y) {
      for (int x = 0; x < m; ++x) {
        const int s = 2 * m;
        const int sum = src[(2 * y) * s + 2 * x] + src[(2 * y) * s + 2 * x + 1] +
                        src[(2 * y + 1) * s + 2 * x] + src[(2 * y + 1) * s + 2 * x + 1];
        dst[y * m + x] = static_cast<std::uint8_t>((sum + 2) / 4);
      }
    }
  }
}

void SimWorld::BuildLandmarks(std::uint64_t seed) noexcept {
  Rng rng{seed ^ 0x1a2b3c4dull};
  double total_area = 0.0;
  for (const SimPlane& p : planes_) {
    if (p.textured) total_area += std::fmin(p.extent_s * p.extent_t, 400.0);
  }
  landmark_count_ = 0;
  if (total_area <= 0.0) return;
  const double density = static_cast<double>(kMaxLandmarks) / total_area;
  for (const SimPlane& p : planes_) {
    if (!p.textured) continue;
    const int count = static_cast<int>(std::fmin(p.extent_s * p.extent_t, 400.0) * density);
    for (int k = 0; k < count && landmark_count_ < kMaxLandmarks; ++k) {
      landmarks_[landmark_count_++] = p.origin + rng.Uniform(0.0, p.extent_s) * p.axis_s +
                                      rng.Uniform(0.0, p.extent_t) * p.axis_t;
    }
  }
}

RigPose SimWorld::RightPose(const RigPose& left) const noexcept {
  RigPose right = left;
  right.position_w = left.position_w + left.rotation_wc * Eigen::Vector3d(calibration_.baseline_m, 0, 0);
  return right;
}

bool SimWorld::Occluded(const Eigen::Vector3d& camera_w, const Eigen::Vector3d& point_w) const noexcept {
  const Eigen::Vector3d dir = point_w - camera_w;
  for (const SimPlane& p : planes_) {
    const Eigen::Vector3d n = p.axis_s.cross(p.axis_t);
    const double den = n.dot(dir);
    if (std::fabs(den) < 1e-12) continue;
    const double lambda = n.dot(p.origin - camera_w) / den;
    if (lambda <= 1e-4 || lambda >= 1.0 - 1e-4) continue;
    const Eigen::Vector3d q = camera_w + lambda * dir - p.origin;
    const double s = q.dot(p.axis_s), t = q.dot(p.axis_t);
    if (s >= 0.0 && s <= p.extent_s && t >= 0.0 && t <= p.extent_t) return true;
  }
  return false;
}

std::size_t SimWorld::Observe(const RigPose& left, VectorRef<GtObservation>& out) const noexcept {
  out.clear();
  std::size_t overflow = 0;
  const Eigen::Matrix3d r_cw = left.rotation_wc.toRotationMatrix().transpose();
  const RigPose right = RightPose(left);
  const double w = calibration_.width - 1, h = calibration_.height - 1;
  for (std::size_t i = 0; i < landmark_count_; ++i) {
    const Eigen::Vector3d pc = r_cw * (landmarks_[i] - left.position_w);
    if (pc.z() < 0.1) continue;
    GtObservation o;
    o.track_id = static_cast<std::uint32_t>(i);
    o.u_left = calibration_.fx * pc.x() / pc.z() + calibration_.cx;
    o.v_left = calibration_.fy * pc.y() / pc.z() + calibration_.cy;
    o.u_right = calibration_.fx * (pc.x() - calibration_.baseline_m) / pc.z() + calibration_.cx;
    o.depth_m = pc.z();
    if (o.u_left < 0 || o.u_left > w || o.v_left < 0 || o.v_left > h || o.u_right < 0 || o.u_right > w) {
      continue;
    }
    if (Occluded(left.position_w, landmarks_[i]) || Occluded(right.position_w, landmarks_[i])) continue;
    if (!out.push_back(o)) ++overflow;
  }
  return overflow;
}

}  // namespace swba::drivers
