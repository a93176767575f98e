#include "estimator/frontend/rectifier.hpp"

#include <algorithm>
#include <cmath>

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
  if (rect.width <= 0 || rect.height <= 0 || raw.width <= 1 || raw.height <= 1 ||
      raw.width > 16384 || raw.height > 16384) {
    return Status(StatusCode::kInvalidArgument, "image size out of range", "resolution");
  }
  width_ = rect.width;
  height_ = rect.height;
  src_width_ = raw.width;
  src_height_ = raw.height;
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  tap_.assign(n, kInvalid);
  frac_.assign(n, 0);
  valid_.assign(n, 0);
  constexpr double kScale = 1 << kFractionBits;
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
      if (ax == (1 << kFractionBits)) { ax = 0; ++x0; }
      if (ay == (1 << kFractionBits)) { ay = 0; ++y0; }
      if (x0 > src_width_ - 2) { x0 = src_width_ - 2; ax = (1 << kFractionBits) - 1; }
      if (y0 > src_height_ - 2) { y0 = src_height_ - 2; ay = (1 << kFractionBits) - 1; }
      tap_[i] = y0 * src_width_ + x0;
      frac_[i] = static_cast<std::uint16_t>((ax << 8) | ay);
      valid_[i] = 1;
    }
  }
  return Status::Ok();
}

void RemapTable::Apply(const ImageView& src, const MutableImageView& dst) const noexcept {
  // out = ((p00 (256 - ax) + p01 ax) (256 - ay) + (p10 (256 - ax) + p11 ax) ay + 2^15) >> 16
  const bool dense = src.stride == src_width_;
  for (int v = 0; v < height_; ++v) {
    std::uint8_t* out = dst.Row(v);
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_);
    const std::int32_t* tr = tap_.data() + row;
    const std::uint16_t* fr = frac_.data() + row;
    for (int u = 0; u < width_; ++u) {
      const std::int32_t tap = tr[u];
      if (tap < 0) {
        out[u] = 0;
        continue;
      }
      const std::uint8_t* p =
          dense ? src.data + tap : src.Row(tap / src_width_) + tap % src_width_;
      const int ax = fr[u] >> 8, ay = fr[u] & 0xff;
      const int top = p[0] * (256 - ax) + p[1] * ax;
      const int bottom = p[src.stride] * (256 - ax) + p[src.stride + 1] * ax;
      out[u] = static_cast<std::uint8_t>((top * (256 - ay) + bottom * ay + (1 << 15)) >> 16);
    }
  }
}

}  // namespace swba::frontend
