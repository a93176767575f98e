#include "estimator/frontend/rectifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace swba::frontend {

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

Status ComputeStereoRectification(const StereoCalibration& calib,
                                  StereoRectification* out) noexcept {
  SWBA_RETURN_IF_ERROR(calib.Validate());
  const Mat4 T = calib.T_right_left.Matrix();
  if (!T.allFinite()) {
    return Status(StatusCode::kInvalidArgument, "must be finite", "T_right_left");
  }
  StereoRectification r;
  if (calib.rectified) {
    r.model = calib.Rectified();
    r.pass_through = true;
    SWBA_RETURN_IF_ERROR(r.model.Validate());
    *out = r;
    return Status::Ok();
  }
  // Right camera centre in left coordinates: p_right = R p_left + t  =>  c = -R^T t.
  const Mat3 R = T.block<3, 3>(0, 0);
  const Vec3 t = T.block<3, 1>(0, 3);
  const Vec3 c_right = -R.transpose() * t;
  const double b = c_right.norm();
  // Fusiello's construction: x along the baseline (the right camera sits at +b on x),
  // z the mean optical axis made orthogonal to x, y = z cross x.
  const Vec3 e_x = c_right / b;
  const Vec3 z_mean = (Vec3(0.0, 0.0, 1.0) + R.transpose() * Vec3(0.0, 0.0, 1.0)).normalized();
  Vec3 e_y = z_mean.cross(e_x);
  if (!(e_y.norm() > 1e-6)) {
    return Status(StatusCode::kInvalidArgument, "baseline parallel to the optical axis",
                  "T_right_left");
  }
  e_y.normalize();
  const Vec3 e_z = e_x.cross(e_y);
  r.R_rect_left.row(0) = e_x.transpose();
  r.R_rect_left.row(1) = e_y.transpose();
  r.R_rect_left.row(2) = e_z.transpose();
  // p_rect = R_rect_left p_left = R_rect_left R^T (p_right - t).
  r.R_rect_right = r.R_rect_left * R.transpose();

  // Common pinhole: the mean focal length keeps the resolution of the raw images at the
  // centre; the principal point puts the mean of the two raw image centres (seen through
  // the rectifying rotations) at the rectified image centre, so the field is cropped
  // symmetrically (Bouguet's alpha = 0 idea without the search). A wide lens (a fisheye's
  // f is pixels per radian) would give a pinhole field near 180 degrees whose border is
  // stretched by 1 / cos^2 of the angle: the focal length grows instead until the wider
  // image side spans kMaxRectifiedFovDeg (docs/frontend.md, "Camera models").
  const double f_mean = 0.25 * (calib.left.fx + calib.left.fy + calib.right.fx + calib.right.fy);
  const double half_side = 0.5 * std::max(calib.left.width, calib.left.height);
  const double f_min = half_side / std::tan(0.5 * kMaxRectifiedFovDeg * (kPi / 180.0));
  const double f = std::max(f_mean, f_min);
  const PinholeCamera* raw[2] = {&calib.left, &calib.right};
  const Mat3* rot[2] = {&r.R_rect_left, &r.R_rect_right};
  Vec2 mean_centre = Vec2::Zero();
  for (int i = 0; i < 2; ++i) {
    Vec2 m;
    SWBA_RETURN_IF_ERROR(raw[i]->Unproject(
        Vec2(0.5 * (raw[i]->width - 1), 0.5 * (raw[i]->height - 1)), &m));
    const Vec3 ray = *rot[i] * Vec3(m.x(), m.y(), 1.0);
    mean_centre += 0.5 * Vec2(ray.x() / ray.z(), ray.y() / ray.z());
  }
  r.model.fx = f;
  r.model.fy = f;
  r.model.width = calib.left.width;
  r.model.height = calib.left.height;
  r.model.cx = 0.5 * (r.model.width - 1) - f * mean_centre.x();
  r.model.cy = 0.5 * (r.model.height - 1) - f * mean_centre.y();
  r.model.baseline = b;
  SWBA_RETURN_IF_ERROR(r.model.Validate());
  *out = r;
  return Status::Ok();
}

bool RectifiedToRaw(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                    double u, double v, double* u_raw, double* v_raw) noexcept {
  const Vec3 ray_rect((u - rect.cx) / rect.fx, (v - rect.cy) / rect.fy, 1.0);
  const Vec3 ray_raw = R_rect_raw.transpose() * ray_rect;
  Vec2 uv;
  if (!raw.Project(ray_raw, &uv).ok()) return false;
  *u_raw = uv.x();
  *v_raw = uv.y();
  return std::isfinite(uv.x()) && std::isfinite(uv.y());
}

Status RawToRectified(const StereoPinhole& rect, const Mat3& R_rect_raw, const PinholeCamera& raw,
                      double u_raw, double v_raw, double* u, double* v) noexcept {
  Vec2 m;
  SWBA_RETURN_IF_ERROR(raw.Unproject(Vec2(u_raw, v_raw), &m));
  const Vec3 p = R_rect_raw * Vec3(m.x(), m.y(), 1.0);
  if (!(p.z() > 1e-9)) return Status(StatusCode::kOutOfRange, "ray behind the rectified camera");
  *u = rect.fx * p.x() / p.z() + rect.cx;
  *v = rect.fy * p.y() / p.z() + rect.cy;
  return Status::Ok();
}

Status RemapTable::Init(const StereoPinhole& rect, const Mat3& R_rect_raw,
                        const PinholeCamera& raw) noexcept {
  // n = W H < 2^28 keeps every tap offset below 2^28 and makes the reciprocal division of
  // the strided path exact (RowOf).
  if (rect.width <= 0 || rect.height <= 0 || raw.width <= 1 || raw.height <= 1 ||
      raw.width > 16384 || raw.height > 16384 ||
      static_cast<std::int64_t>(raw.width) * raw.height >= (std::int64_t{1} << 28)) {
    return Status(StatusCode::kInvalidArgument, "image size out of range", "resolution");
  }
  width_ = rect.width;
  height_ = rect.height;
  src_width_ = raw.width;
  src_height_ = raw.height;
  // m = ceil(2^42 / W): floor(n m / 2^42) = floor(n / W) for every n < 2^42 / W, which
  // covers n < W H < 2^28 since H <= 2^14; and n m < W 2^14 (2^42 / W + 1) <= 2^56 + 2^28
  // < 2^64.
  row_magic_ = ((std::uint64_t{1} << kRowShift) + static_cast<std::uint64_t>(src_width_) - 1) /
               static_cast<std::uint64_t>(src_width_);
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  tap_.assign(n, 0);
  frac_.assign(n, 0);
  valid_.assign(n, 0);
  constexpr double kScale = 1 << kFractionBits;
  constexpr int kOne = 1 << kFractionBits;
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) +
                            static_cast<std::size_t>(u);
      double xs = 0.0, ys = 0.0;
      if (!RectifiedToRaw(rect, R_rect_raw, raw, u, v, &xs, &ys)) continue;
      // Both taps of the bilinear interpolation must be inside the source image.
      if (!(xs >= 0.0 && ys >= 0.0 && xs < src_width_ - 1 && ys < src_height_ - 1)) continue;
      const double fx_floor = std::floor(xs), fy_floor = std::floor(ys);
      int ax = static_cast<int>(std::lround((xs - fx_floor) * kScale));
      int ay = static_cast<int>(std::lround((ys - fy_floor) * kScale));
      int x0 = static_cast<int>(fx_floor), y0 = static_cast<int>(fy_floor);
      // A fraction that rounds to 1.0 moves to the next tap (still inside: xs < w - 1).
      if (ax == kOne) { ax = 0; ++x0; }
      if (ay == kOne) { ay = 0; ++y0; }
      if (x0 > src_width_ - 2) { x0 = src_width_ - 2; ax = kOne - 1; }
      if (y0 > src_height_ - 2) { y0 = src_height_ - 2; ay = kOne - 1; }
      tap_[i] = y0 * src_width_ + x0;
      frac_[i] = static_cast<std::uint16_t>((ax << 8) | ay);
      valid_[i] = 1;
    }
  }
  return Status::Ok();
}

namespace {

// Load16's word holds the left tap in its low byte only in little-endian memory order.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "RemapTable reads taps little-endian");

inline std::uint16_t Load16(const std::uint8_t* p) noexcept {
  std::uint16_t v;
  std::memcpy(&v, p, sizeof(v));  // one unaligned 16-bit load
  return v;
}

// Pass 1, scalar (NEON has no gather; AVX2's cannot load bytes): the two taps of the top
// row as one 16-bit word (p00 in the low byte on a little-endian target), and those of the
// bottom row. Dense source: the tap offsets address it directly.
inline void GatherDense(const std::uint8_t* __restrict src, int stride,
                        const std::int32_t* __restrict tap, int n, std::uint16_t* __restrict top,
                        std::uint16_t* __restrict bottom) noexcept {
  const std::uint8_t* below = src + stride;
  for (int i = 0; i < n; ++i) {
    top[i] = Load16(src + tap[i]);
    bottom[i] = Load16(below + tap[i]);
  }
}

// A source with stride S != W: tap y0 W + x0 sits at y0 S + x0 = tap + y0 (S - W), with
// y0 = floor(tap / W) by the reciprocal multiply of Init.
inline void GatherStrided(const std::uint8_t* __restrict src, int stride, int src_width,
                          std::uint64_t magic, const std::int32_t* __restrict tap, int n,
                          std::uint16_t* __restrict top, std::uint16_t* __restrict bottom) noexcept {
  const std::ptrdiff_t pad = stride - src_width;
  for (int i = 0; i < n; ++i) {
    const std::uint64_t t = static_cast<std::uint64_t>(tap[i]);
    const auto y0 = static_cast<std::ptrdiff_t>((t * magic) >> RemapTable::kRowShift);
    const std::uint8_t* p = src + (static_cast<std::ptrdiff_t>(tap[i]) + y0 * pad);
    top[i] = Load16(p);
    bottom[i] = Load16(p + stride);
  }
}

// Pass 2, vectorised in 16-bit lanes (GCC: 16 pixels per AVX2 op, 8 per NEON op), the
// integers of the header's formula exactly:
//   top = 256 p00 + ax (p01 - p00)   in [0, 65280]: computed modulo 2^16, exact
//   with top = 256 th + tl, bottom = 256 bh + bl (high and low bytes):
//   top (256 - ay) + bottom ay = 256 A + B,  A = th (256 - ay) + bh ay,
//                                            B = tl (256 - ay) + bl ay,  both <= 65280
//   (256 A + B + 2^15) >> 16 = (A + (B >> 8) + 128) >> 8   (A integer: the floors nest)
// and the last sum stays below 2^16 because the result is at most 255. Pixels without a
// source are multiplied by their validity byte 0.
inline void Blend(const std::uint16_t* __restrict top_pair, const std::uint16_t* __restrict bottom_pair,
                  const std::uint16_t* __restrict frac, const std::uint8_t* __restrict valid, int n,
                  std::uint8_t* __restrict out) noexcept {
  for (int i = 0; i < n; ++i) {
    const auto ax = static_cast<std::uint16_t>(frac[i] >> 8);
    const auto ay = static_cast<std::uint16_t>(frac[i] & 0xff);
    const auto ry = static_cast<std::uint16_t>(256 - ay);
    const auto p00 = static_cast<std::uint16_t>(top_pair[i] & 0xff);
    const auto p01 = static_cast<std::uint16_t>(top_pair[i] >> 8);
    const auto p10 = static_cast<std::uint16_t>(bottom_pair[i] & 0xff);
    const auto p11 = static_cast<std::uint16_t>(bottom_pair[i] >> 8);
    const auto top = static_cast<std::uint16_t>(p00 * 256 + ax * (p01 - p00));
    const auto bottom = static_cast<std::uint16_t>(p10 * 256 + ax * (p11 - p10));
    const auto a = static_cast<std::uint16_t>((top >> 8) * ry + (bottom >> 8) * ay);
    const auto b = static_cast<std::uint16_t>((top & 0xff) * ry + (bottom & 0xff) * ay);
    const auto value = static_cast<std::uint16_t>((a + (b >> 8) + 128) >> 8);
    out[i] = static_cast<std::uint8_t>(value * valid[i]);
  }
}

}  // namespace

void RemapTable::Apply(const ImageView& src, const MutableImageView& dst) const noexcept {
  std::uint16_t top[kChunk], bottom[kChunk];
  const bool dense = src.stride == src_width_;
  for (int v = 0; v < height_; ++v) {
    std::uint8_t* out = dst.Row(v);
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_);
    for (int u0 = 0; u0 < width_; u0 += kChunk) {
      const int n = width_ - u0 < kChunk ? width_ - u0 : kChunk;
      const std::size_t i = row + static_cast<std::size_t>(u0);
      if (dense) {
        GatherDense(src.data, src.stride, tap_.data() + i, n, top, bottom);
      } else {
        GatherStrided(src.data, src.stride, src_width_, row_magic_, tap_.data() + i, n, top, bottom);
      }
      Blend(top, bottom, frac_.data() + i, valid_.data() + i, n, out + u0);
    }
  }
}

}  // namespace swba::frontend
