// SimWorld's renderer: the view of the textured planes from a camera pose, ray cast row by
// row (the derivation is in sim_world.hpp).
//
//   ProjectPlanes  per plane: clip to z >= near, project, the image bounding box, and the
//                  plane's normal, axes and constants in the camera frame
//   CastRow        per row: the nearest plane hit of every pixel (depth, texture s, t)
//   ShadeRow       per row: sky, flat or mip-mapped texture shade, sensor noise, rounding
#include <cmath>
#include <cstring>

#include "drivers/sim/sim_world.hpp"

namespace swba::drivers {
namespace {

constexpr float kNearM = 0.05f;  // nearest renderable depth [m]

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

// A plane in the camera frame of one Render: normal and axes, constants, extents.
struct SimWorld::PlaneFrame {
  Eigen::Vector3f n, s, t;
  float num, s0, t0, ls, lt;
};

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

void SimWorld::ProjectPlanes(const RigPose& pose, int width, int height, PlaneFrame* frames) noexcept {
  const Eigen::Matrix3d r_cw = pose.rotation_wc.toRotationMatrix().transpose();
  const Eigen::Vector3d c = pose.position_w;
  const float fx = static_cast<float>(calibration_.fx), fy = static_cast<float>(calibration_.fy);
  const float cx = static_cast<float>(calibration_.cx), cy = static_cast<float>(calibration_.cy);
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
}

void SimWorld::CastRow(int v, float y, const PlaneFrame* frames) noexcept {
  float* depth = depth_.data();
  float* ts = tex_s_.data();
  float* tt = tex_t_.data();
  float* den_row = denom_.data();
  std::int16_t* id = plane_id_.data();
  const float* xu = x_of_u_.data();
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
}

void SimWorld::ShadeRow(int v, float y, int width, float inv_fx2, int noise_amplitude, std::uint64_t* noise_state_io,
                        MutableImageView out) const noexcept {
  const float* depth = depth_.data();
  const float* ts = tex_s_.data();
  const float* tt = tex_t_.data();
  const float* den_row = denom_.data();
  const std::int16_t* id = plane_id_.data();
  const float* xu = x_of_u_.data();
  std::uint64_t noise_state = *noise_state_io;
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
  *noise_state_io = noise_state;
}

void SimWorld::Render(const RigPose& pose, int noise_amplitude, std::uint64_t noise_seed,
                      MutableImageView out) noexcept {
  const int width = out.width < calibration_.width ? out.width : calibration_.width;
  const int height = out.height < calibration_.height ? out.height : calibration_.height;
  const float fx = static_cast<float>(calibration_.fx), fy = static_cast<float>(calibration_.fy);
  const float cy = static_cast<float>(calibration_.cy);
  const float inv_fx2 = 1.0f / (fx * fx);
  static_assert(kMaxPlanes <= 32767, "plane ids are int16");
  PlaneFrame frames[kMaxPlanes];
  ProjectPlanes(pose, width, height, frames);
  std::uint64_t noise_state = noise_seed * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull;
  float* depth = depth_.data();
  std::int16_t* id = plane_id_.data();
  for (int v = 0; v < height; ++v) {
    const float y = (static_cast<float>(v) - cy) / fy;
    for (int u = 0; u < width; ++u) {
      depth[u] = 1e30f;
      id[u] = -1;
    }
    CastRow(v, y, frames);
    ShadeRow(v, y, width, inv_fx2, noise_amplitude, &noise_state, out);
  }
}

}  // namespace swba::drivers
