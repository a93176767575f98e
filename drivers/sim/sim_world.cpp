#include "drivers/sim/sim_world.hpp"

#include <cmath>
#include <cstring>

namespace swba::drivers {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNearM = 0.05f;  // nearest renderable depth [m]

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

// Left camera orientation for a heading psi in the world's x-y plane (world z up), with
// pitch, roll and an extra yaw applied in the camera frame [rad].
Eigen::Quaterniond Orientation(double heading, double pitch, double roll, double extra_yaw) {
  Eigen::Matrix3d base;
  base.col(0) = Eigen::Vector3d(std::sin(heading), -std::cos(heading), 0.0);  // x right
  base.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);                              // y down
  base.col(2) = Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);   // z forward
  const Eigen::Matrix3d r = base * Eigen::AngleAxisd(extra_yaw, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Eigen::Quaterniond(r).normalized();
}

// Corridor loop: a rounded rectangle of centreline corners (0,0), (16,0), (16,10), (0,10).
constexpr double kLoopLength = 16.0;  // [m]
constexpr double kLoopWidth = 10.0;   // [m]
constexpr double kLoopRadius = 0.8;   // corner radius [m]
constexpr double kLoopSpeed = 1.0;    // [m/s]
double LoopPerimeter() {
  return 2.0 * (kLoopLength + kLoopWidth) - 8.0 * kLoopRadius + 2.0 * kPi * kLoopRadius;
}
void LoopPoint(double s, Eigen::Vector2d* p, double* heading) {
  const Eigen::Vector2d corner[4] = {{0.0, 0.0}, {kLoopLength, 0.0}, {kLoopLength, kLoopWidth}, {0.0, kLoopWidth}};
  const Eigen::Vector2d dir[4] = {{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}};
  const double side[4] = {kLoopLength, kLoopWidth, kLoopLength, kLoopWidth};
  s = std::fmod(s, LoopPerimeter());
  if (s < 0) s += LoopPerimeter();
  const double r = kLoopRadius;
  for (int i = 0; i < 4; ++i) {
    const double straight = side[i] - 2.0 * r;
    const double psi = kPi / 2.0 * i;
    if (s <= straight) {
      *p = corner[i] + r * dir[i] + s * dir[i];
      *heading = psi;
      return;
    }
    s -= straight;
    const double arc = kPi / 2.0 * r;
    if (s <= arc || i == 3) {
      const int j = (i + 1) % 4;
      const Eigen::Vector2d centre = corner[j] - r * dir[i] + r * dir[j];
      const double h = psi + std::fmin(s, arc) / r;
      *p = centre + r * Eigen::Vector2d(std::cos(h - kPi / 2.0), std::sin(h - kPi / 2.0));
      *heading = h;
      return;
    }
    s -= arc;
  }
}

// Sutherland-Hodgman clip of a polygon against z >= near; returns the vertex count.
int ClipNear(const Eigen::Vector3f* in, int n, Eigen::Vector3f* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3f& a = in[i];
    const Eigen::Vector3f& b = in[(i + 1) % n];
    const bool a_in = a.z() >= kNearM;
    const bool b_in = b.z() >= kNearM;
    if (a_in) out[m++] = a;
    if (a_in != b_in) {
      const float t = (kNearM - a.z()) / (b.z() - a.z());
      out[m++] = a + t * (b - a);
    }
  }
  return m;
}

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
  Rng rng{seed ^ 0x5157u};
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  auto wall = [&](Eigen::Vector3d origin, Eigen::Vector3d s, double ls, Eigen::Vector3d t, double lt,
                  float albedo, bool textured, float tpm) {
    SimPlane p;
    p.origin = origin; p.axis_s = s; p.extent_s = ls; p.axis_t = t; p.extent_t = lt;
    p.albedo = albedo; p.textured = textured; p.texels_per_m = tpm;
    AddPlane(p);
  };
  switch (scenario) {
    case SimScenario::kCorridorLoop: {
      const double h = 2.6;
      wall({-1, -1, 0}, ex, 18, ez, h, 1.0f, true, 100);
      wall({17, -1, 0}, ey, 12, ez, h, 0.9f, true, 100);
      wall({-1, 11, 0}, ex, 18, ez, h, 1.0f, true, 100);
      wall({-1, -1, 0}, ey, 12, ez, h, 0.9f, true, 100);
      wall({1, 1, 0}, ex, 14, ez, h, 0.85f, true, 100);
      wall({15, 1, 0}, ey, 8, ez, h, 0.95f, true, 100);
      wall({1, 9, 0}, ex, 14, ez, h, 0.85f, true, 100);
      wall({1, 1, 0}, ey, 8, ez, h, 0.95f, true, 100);
      wall({-1, -1, 0}, ex, 18, ey, 12, 0.7f, true, 60);
      wall({-1, -1, h}, ex, 18, ey, 12, 0.6f, true, 60);
      const double boxes[6][2] = {{4, -0.95}, {11, -0.95}, {16.5, 3}, {12, 10.5}, {5, 10.5}, {-0.95, 6}};
      for (const auto& b : boxes) AddBox({b[0], b[1], 0}, {0.45, 0.45, 1.1}, 0.8f, true, 100.0f);
      break;
    }
    case SimScenario::kOutdoorDrive: {
      wall({-50, -80, 0}, ex, 700, ey, 160, 0.75f, true, 20);
      for (int side = -1; side <= 1; side += 2) {
        for (double x = -10; x < 560; x += rng.Uniform(14, 24)) {
          const double sx = rng.Uniform(6, 14), sy = rng.Uniform(5, 10), sz = rng.Uniform(4, 18);
          const double y0 = side > 0 ? rng.Uniform(9, 16) : -rng.Uniform(9, 16) - sy;
          AddBox({x, y0, 0}, {sx, sy, sz}, static_cast<float>(rng.Uniform(0.6, 1.0)), false, 15.0f);
        }
      }
      wall({1500, -1500, 0}, ey, 3000, ez, 400, 0.9f, true, 0.5f);
      wall({-200, 800, 0}, ex, 1800, ez, 300, 0.8f, true, 0.5f);
      wall({-200, -800, 0}, ex, 1800, ez, 300, 0.8f, true, 0.5f);
      break;
    }
    case SimScenario::kAggressiveRotation:
    case SimScenario::kPureRotation:
    case SimScenario::kStandingStill:
    case SimScenario::kSpin180: {
      wall({-5, -4, 0}, ex, 10, ez, 3, 1.0f, true, 100);
      wall({-5, 4, 0}, ex, 10, ez, 3, 0.9f, true, 100);
      wall({-5, -4, 0}, ey, 8, ez, 3, 0.95f, true, 100);
      wall({5, -4, 0}, ey, 8, ez, 3, 0.85f, true, 100);
      wall({-5, -4, 0}, ex, 10, ey, 8, 0.7f, true, 60);
      wall({-5, -4, 3}, ex, 10, ey, 8, 0.6f, true, 60);
      for (int i = 0; i < 5; ++i) {
        const double a = 2.0 * kPi * i / 5.0 + rng.Uniform(-0.3, 0.3);
        const double r = rng.Uniform(1.8, 3.2);
        const double s = rng.Uniform(0.5, 1.1);
        AddBox({r * std::cos(a) - s / 2, r * std::sin(a) - s / 2, 0}, {s, s, rng.Uniform(0.6, 1.6)},
               0.8f, true, 100.0f);
      }
      break;
    }
    case SimScenario::kTextureless: {
      const double h = 2.6;
      const double seg[3][2] = {{0, 20}, {20, 40}, {40, 60}};
      for (int i = 0; i < 3; ++i) {
        const bool textured = i != 1;
        const double x0 = seg[i][0], len = seg[i][1] - seg[i][0];
        wall({x0, -1, 0}, ex, len, ez, h, 0.95f, textured, 100);
        wall({x0, 1, 0}, ex, len, ez, h, 0.9f, textured, 100);
        wall({x0, -1, 0}, ex, len, ey, 2, 0.7f, textured, 60);
        wall({x0, -1, h}, ex, len, ey, 2, 0.6f, textured, 60);
      }
      wall({0, -1, 0}, ey, 2, ez, h, 1.0f, true, 100);
      wall({60, -1, 0}, ey, 2, ez, h, 1.0f, true, 100);
      break;
    }
    case SimScenario::kLeaveView: {
      // A 16 m x 16 m courtyard open to the sky: walls 3 m tall, so from the centre at
      // 1.5 m their tops are 11 degrees above the horizon, far below the tilted view.
      const double h = 3.0;
      wall({-8, -8, 0}, ex, 16, ez, h, 1.0f, true, 100);
      wall({-8, 8, 0}, ex, 16, ez, h, 0.9f, true, 100);
      wall({-8, -8, 0}, ey, 16, ez, h, 0.95f, true, 100);
      wall({8, -8, 0}, ey, 16, ez, h, 0.85f, true, 100);
      wall({-8, -8, 0}, ex, 16, ey, 16, 0.7f, true, 60);
      for (int i = 0; i < 4; ++i) {
        const double a = 2.0 * kPi * (i + 0.5) / 4.0;
        AddBox({4.5 * std::cos(a) - 0.4, 4.5 * std::sin(a) - 0.4, 0}, {0.8, 0.8, 1.2}, 0.8f, true, 100.0f);
      }
      break;
    }
    case SimScenario::kTextureRich: {
      // Looking sideways through a dense row of textured slats (0.12 m every 0.6 m, 1 m
      // away) at a densely textured wall 12 m away, driven past at 1.5 m/s. The far wall
      // barely moves in the image (median parallax stays low, keyframes are not forced by
      // it) while the slats sweep over it at 34 px per frame, hiding and revealing its
      // corners: every revealed corner is a new track and a new landmark, several hundred
      // per second, far more than the pool holds (it runs full, eviction applies).
      const double len = 90.0;
      wall({-5, 12, 0}, ex, len, ez, 9, 1.0f, true, 40);
      wall({-5, -1, 0}, ex, len, ez, 9, 0.9f, true, 100);
      wall({-5, -1, 0}, ex, len, ey, 13, 0.75f, true, 100);
      for (double x = -3.0; x < len - 6.0; x += 0.6) {
        wall({x, 1.0, 0}, ex, 0.12, ez, 2.6, static_cast<float>(rng.Uniform(0.7, 1.0)), true, 300);
      }
      break;
    }
  }
  const std::size_t w = static_cast<std::size_t>(calibration.width);
  SWBA_RETURN_IF_ERROR(depth_.Allocate(w));
  SWBA_RETURN_IF_ERROR(tex_s_.Allocate(w));
  SWBA_RETURN_IF_ERROR(tex_t_.Allocate(w));
  SWBA_RETURN_IF_ERROR(denom_.Allocate(w));
  SWBA_RETURN_IF_ERROR(plane_id_.Allocate(w));
  SWBA_RETURN_IF_ERROR(x_of_u_.Allocate(w));
  for (std::size_t u = 0; u < w; ++u) {
    x_of_u_[u] = static_cast<float>((static_cast<double>(u) - calibration.cx) / calibration.fx);
  }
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

double SimWorld::DurationS() const noexcept {
  switch (scenario_) {
    case SimScenario::kCorridorLoop: return 3.0 * LoopPerimeter() / kLoopSpeed;
    case SimScenario::kOutdoorDrive: return 60.0;
    case SimScenario::kAggressiveRotation: return 30.0;
    case SimScenario::kPureRotation: return 30.0;
    case SimScenario::kTextureless: return 55.0;
    case SimScenario::kStandingStill: return 90.0;
    case SimScenario::kLeaveView: return 16.0;
    case SimScenario::kSpin180: return 14.0;
    case SimScenario::kTextureRich: return 55.0;
  }
  return 0.0;
}

RigPose SimWorld::PoseAt(double t) const noexcept {
  RigPose pose;
  const double w = 2.0 * kPi;
  switch (scenario_) {
    case SimScenario::kCorridorLoop: {
      Eigen::Vector2d p;
      double heading = 0.0;
      LoopPoint(kLoopSpeed * t, &p, &heading);
      pose.position_w = Eigen::Vector3d(p.x(), p.y(), 1.2 + 0.02 * std::sin(w * 0.9 * t));
      pose.rotation_wc = Orientation(heading, 0.035 * std::sin(w * 0.5 * t), 0.02 * std::sin(w * 0.3 * t),
                                     0.05 * std::sin(w * 0.23 * t));
      break;
    }
    case SimScenario::kOutdoorDrive: {
      const double x = 6.0 * t;
      const double y = 3.0 * std::sin(x / 50.0);
      const double heading = std::atan(3.0 / 50.0 * std::cos(x / 50.0));
      pose.position_w = Eigen::Vector3d(x, y, 1.5 + 0.03 * std::sin(w * 1.3 * t));
      pose.rotation_wc = Orientation(heading, 0.01 * std::sin(w * 0.7 * t), 0.01 * std::sin(w * 0.4 * t), 0.0);
      break;
    }
    case SimScenario::kAggressiveRotation: {
      pose.position_w = Eigen::Vector3d(0.8 * std::cos(0.3 * t), 0.8 * std::sin(0.3 * t),
                                        1.5 + 0.1 * std::sin(0.7 * t));
      pose.rotation_wc = Orientation(0.3 * t + 1.0 * std::sin(w * 0.45 * t), 0.35 * std::sin(w * 0.6 * t),
                                     0.25 * std::sin(w * 0.5 * t), 0.0);
      break;
    }
    case SimScenario::kPureRotation: {
      pose.position_w = Eigen::Vector3d(0.0, 0.0, 1.5);
      pose.rotation_wc = Orientation(1.2 * std::sin(w * 0.08 * t), 0.2 * std::sin(w * 0.13 * t), 0.0, 0.0);
      break;
    }
    case SimScenario::kTextureless: {
      // Looking down the corridor, the textured far end stays in view from anywhere in the
      // blank stretch (measured: 195 of 200 frames deep inside it tracked good on it), so
      // there the rig turns to face the blank side wall 1 m away: from x = 22 m to 24 m
      // the view yaws 90 degrees left (half-cosine, peak 0.79 rad/s), stays on the wall
      // until x = 36 m and turns back by x = 38 m. In between nothing textured is in view.
      const double x = 1.5 + 1.0 * t;
      double yaw = 0.0;
      if (x >= 22.0 && x < 24.0) yaw = kPi / 4.0 * (1.0 - std::cos(kPi * (x - 22.0) / 2.0));
      else if (x >= 24.0 && x < 36.0) yaw = kPi / 2.0;
      else if (x >= 36.0 && x < 38.0) yaw = kPi / 4.0 * (1.0 + std::cos(kPi * (x - 36.0) / 2.0));
      pose.position_w = Eigen::Vector3d(x, 0.1 * std::sin(0.3 * t), 1.2);
      pose.rotation_wc = Orientation(yaw + 0.03 * std::cos(0.3 * t), 0.02 * std::sin(w * 0.4 * t), 0.0, 0.0);
      break;
    }
    case SimScenario::kStandingStill: {
      // Exactly the same pose at every instant (the images differ only by the sensor noise).
      pose.position_w = Eigen::Vector3d(0.3, -0.2, 1.4);
      pose.rotation_wc = Orientation(0.4, 0.05, 0.0, 0.0);
      break;
    }
    case SimScenario::kLeaveView: {
      // A slow walk along y, facing +x; from 3 s to 5 s the view tilts up to 85 degrees
      // (only sky in the image from about 4 s), stays there until 8 s, and comes back down
      // by 10 s. Tilt profile: half-cosine ramps (peak rate 1.1 rad/s).
      const double up = 85.0 * kPi / 180.0;
      double pitch = 0.0;
      if (t >= 3.0 && t < 5.0) pitch = up * 0.5 * (1.0 - std::cos(kPi * (t - 3.0) / 2.0));
      else if (t >= 5.0 && t < 8.0) pitch = up;
      else if (t >= 8.0 && t < 10.0) pitch = up * 0.5 * (1.0 + std::cos(kPi * (t - 8.0) / 2.0));
      pose.position_w = Eigen::Vector3d(-1.0, -2.0 + 0.25 * t, 1.5);
      pose.rotation_wc = Orientation(0.1 * std::sin(0.4 * t), pitch, 0.0, 0.0);
      break;
    }
    case SimScenario::kSpin180: {
      // Still until 2 s, a 180-degree yaw in 2 s (half-cosine: peak 2.47 rad/s), still
      // until 7 s, the same spin back by 9 s, then still. The camera centre never moves.
      double yaw = 0.0;
      if (t >= 2.0 && t < 4.0) yaw = kPi * 0.5 * (1.0 - std::cos(kPi * (t - 2.0) / 2.0));
      else if (t >= 4.0 && t < 7.0) yaw = kPi;
      else if (t >= 7.0 && t < 9.0) yaw = kPi * 0.5 * (1.0 + std::cos(kPi * (t - 7.0) / 2.0));
      pose.position_w = Eigen::Vector3d(0.0, 0.0, 1.5);
      pose.rotation_wc = Orientation(0.5 + yaw, 0.05, 0.0, 0.0);
      break;
    }
    case SimScenario::kTextureRich: {
      const double x = 1.5 * t;
      pose.position_w = Eigen::Vector3d(x, 0.05 * std::sin(0.5 * t), 1.2 + 0.03 * std::sin(w * 0.3 * t));
      pose.rotation_wc = Orientation(kPi / 2.0 + 0.1 * std::sin(w * 0.1 * t), 0.03 * std::sin(w * 0.25 * t), 0.0, 0.0);
      break;
    }
  }
  return pose;
}

RigPose SimWorld::RightPose(const RigPose& left) const noexcept {
  RigPose right = left;
  right.position_w = left.position_w + left.rotation_wc * Eigen::Vector3d(calibration_.baseline_m, 0, 0);
  return right;
}

float SimWorld::Sample(int level, float s, float t) const noexcept {
  const int n = kTextureSize >> level;
  const int mask = n - 1;
  static constexpr float kScale[kMipLevels] = {1.0f, 0.5f, 0.25f, 0.125f, 0.0625f, 0.03125f, 0.015625f, 0.0078125f};
  const float scale = kScale[level];
  // Texture coordinates are >= 0 here; the +n keeps them positive after the half-texel
  // shift, so truncation is floor (std::floor is a libm call on some targets).
  const float x = s * scale + static_cast<float>(n) - 0.5f;
  const float y = t * scale + static_cast<float>(n) - 0.5f;
  const int ix = static_cast<int>(x), iy = static_cast<int>(y);
  const float ax = x - static_cast<float>(ix), ay = y - static_cast<float>(iy);
  const int x0 = ix & mask, y0 = iy & mask;
  const int x1 = (x0 + 1) & mask, y1 = (y0 + 1) & mask;
  const std::uint8_t* tex = texture_.data() + level_offset_[level];
  const float a = tex[y0 * n + x0], b = tex[y0 * n + x1], c = tex[y1 * n + x0], d = tex[y1 * n + x1];
  return (a + (b - a) * ax) * (1.0f - ay) + (c + (d - c) * ax) * ay;
}

void SimWorld::Render(const RigPose& pose, int noise_amplitude, std::uint64_t noise_seed,
                      MutableImageView out) noexcept {
  const int width = out.width < calibration_.width ? out.width : calibration_.width;
  const int height = out.height < calibration_.height ? out.height : calibration_.height;
  const Eigen::Matrix3d r_cw = pose.rotation_wc.toRotationMatrix().transpose();
  const Eigen::Vector3d c = pose.position_w;
  const float fx = static_cast<float>(calibration_.fx), fy = static_cast<float>(calibration_.fy);
  const float cx = static_cast<float>(calibration_.cx), cy = static_cast<float>(calibration_.cy);
  const float inv_fx2 = 1.0f / (fx * fx);

  // Per plane: camera-frame normal and axes, constants, and the image bounding box.
  struct PlaneFrame {
    Eigen::Vector3f n, s, t;
    float num, s0, t0, ls, lt;
  };
  static_assert(kMaxPlanes <= 32767, "plane ids are int16");
  PlaneFrame frames[kMaxPlanes];
  for (std::size_t i = 0; i < planes_.size(); ++i) {
    const SimPlane& p = planes_[i];
    RowSpan& span = spans_[i];
    span.v_min = 1;
    span.v_max = 0;
    Eigen::Vector3f corners[4], clipped[8];
    const Eigen::Vector3d cw[4] = {p.origin, p.origin + p.extent_s * p.axis_s,
                                   p.origin + p.extent_s * p.axis_s + p.extent_t * p.axis_t,
                                   p.origin + p.extent_t * p.axis_t};
    for (int k = 0; k < 4; ++k) corners[k] = (r_cw * (cw[k] - c)).cast<float>();
    const int m = ClipNear(corners, 4, clipped);
    if (m < 3) continue;
    float u_lo = 1e9f, u_hi = -1e9f, v_lo = 1e9f, v_hi = -1e9f;
    for (int k = 0; k < m; ++k) {
      const float u = fx * clipped[k].x() / clipped[k].z() + cx;
      const float v = fy * clipped[k].y() / clipped[k].z() + cy;
      u_lo = std::fmin(u_lo, u); u_hi = std::fmax(u_hi, u);
      v_lo = std::fmin(v_lo, v); v_hi = std::fmax(v_hi, v);
    }
    if (u_hi < 0.0f || v_hi < 0.0f || u_lo > static_cast<float>(width - 1) ||
        v_lo > static_cast<float>(height - 1)) {
      continue;
    }
    span.u_min = static_cast<std::int16_t>(std::fmax(0.0f, std::floor(u_lo) - 1.0f));
    span.u_max = static_cast<std::int16_t>(std::fmin(static_cast<float>(width - 1), std::ceil(u_hi) + 1.0f));
    span.v_min = static_cast<std::int16_t>(std::fmax(0.0f, std::floor(v_lo) - 1.0f));
    span.v_max = static_cast<std::int16_t>(std::fmin(static_cast<float>(height - 1), std::ceil(v_hi) + 1.0f));
    PlaneFrame& f = frames[i];
    const Eigen::Vector3d n_w = p.axis_s.cross(p.axis_t);
    f.n = (r_cw * n_w).cast<float>();
    f.s = (r_cw * p.axis_s).cast<float>();
    f.t = (r_cw * p.axis_t).cast<float>();
    f.num = static_cast<float>(n_w.dot(p.origin - c));
    f.s0 = static_cast<float>(p.axis_s.dot(c - p.origin));
    f.t0 = static_cast<float>(p.axis_t.dot(c - p.origin));
    f.ls = static_cast<float>(p.extent_s);
    f.lt = static_cast<float>(p.extent_t);
  }

  std::uint64_t noise_state = noise_seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull;
  float* depth = depth_.data();
  float* ts = tex_s_.data();
  float* tt = tex_t_.data();
  float* den_row = denom_.data();
  std::int16_t* id = plane_id_.data();
  const float* xu = x_of_u_.data();
  for (int v = 0; v < height; ++v) {
    const float y = (static_cast<float>(v) - cy) / fy;
    for (int u = 0; u < width; ++u) {
      depth[u] = 1e30f;
      id[u] = -1;
    }
    for (std::size_t i = 0; i < planes_.size(); ++i) {
      const RowSpan& span = spans_[i];
      if (v < span.v_min || v > span.v_max) continue;
      const PlaneFrame& f = frames[i];
      const float a_den = f.n.y() * y + f.n.z(), b_den = f.n.x();
      const float a_s = f.s.y() * y + f.s.z(), b_s = f.s.x();
      const float a_t = f.t.y() * y + f.t.z(), b_t = f.t.x();
      const std::int16_t pid = static_cast<std::int16_t>(i);
      for (int u = span.u_min; u <= span.u_max; ++u) {
        const float x = xu[u];
        const float den = a_den + b_den * x;
        const float z = f.num / den;
        const float s = f.s0 + z * (a_s + b_s * x);
        const float t = f.t0 + z * (a_t + b_t * x);
        const bool hit = z > kNearM && z < depth[u] && s >= 0.0f && s <= f.ls && t >= 0.0f && t <= f.lt;
        depth[u] = hit ? z : depth[u];
        ts[u] = hit ? s : ts[u];
        tt[u] = hit ? t : tt[u];
        den_row[u] = hit ? den : den_row[u];
        id[u] = hit ? pid : id[u];
      }
    }
    std::uint8_t* dst = out.Row(v);
    const float y2 = y * y;
    for (int u = 0; u < width; ++u) {
      float value;
      if (id[u] < 0) {
        value = 205.0f - 0.08f * static_cast<float>(v);  // sky
      } else {
        const SimPlane& p = planes_[static_cast<std::size_t>(id[u])];
        if (!p.textured) {
          value = p.albedo * 120.0f + 0.3f * ts[u];
        } else {
          // Texels per pixel: ray length per pixel over the obliquity (geometric mean of the
          // footprint's two axes), times the texture density.
          // Squared, to need one square root: texels^2 = (z len / fx)^2 / obliquity * tpm^2.
          // One division and one square root per pixel (obliquity = |den| / len).
          const float x = xu[u];
          const float len2 = x * x + y2 + 1.0f;
          const float len = std::sqrt(len2);
          const float den = std::fmax(std::fabs(den_row[u]), 1e-3f * len);
          const float texels2 = depth[u] * depth[u] * len2 * len * inv_fx2 * p.texels_per_m * p.texels_per_m / den;
          // Mip level = ceil(log2(texels)) from the float exponent of texels^2.
          int level = 0;
          if (texels2 > 1.0f) {
            std::uint32_t bits;
            std::memcpy(&bits, &texels2, sizeof(bits));
            const int exponent = static_cast<int>((bits >> 23) & 0xffu) - 127;  // floor(log2(texels^2))
            level = exponent / 2 + 1;
            if (level > kMipLevels - 1) level = kMipLevels - 1;
          }
          value = p.albedo * Sample(level, ts[u] * p.texels_per_m + p.offset_s,
                                    tt[u] * p.texels_per_m + p.offset_t);
        }
      }
      if (noise_amplitude > 0) {
        noise_state ^= noise_state << 13;
        noise_state ^= noise_state >> 7;
        noise_state ^= noise_state << 17;
        value += static_cast<float>(static_cast<int>(noise_state % static_cast<std::uint64_t>(2 * noise_amplitude + 1)) -
                                    noise_amplitude);
      }
      value = value < 0.0f ? 0.0f : (value > 255.0f ? 255.0f : value);
      dst[u] = static_cast<std::uint8_t>(value + 0.5f > 255.0f ? 255.0f : value + 0.5f);
    }
  }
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
