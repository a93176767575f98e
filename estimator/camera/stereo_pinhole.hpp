// The rectified stereo pinhole model the estimator works in.
//
// A point p = (x, y, z) in the LEFT camera frame (z forward, metres) projects to
//   uL = fx x / z + cx,   vL = fy y / z + cy,   uR = fx (x - b) / z + cx      (pixels)
// with b the baseline (right camera centre at +b along the left camera's x axis).
// The right image row equals vL after rectification, so a stereo observation is
// (uL, vL, uR) and a mono one (uL, vL).
#pragma once

#include <cmath>

#include "common/status.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba {

struct StereoPinhole {
  double fx = 0.0;        // focal length along x [px]
  double fy = 0.0;        // focal length along y [px]
  double cx = 0.0;        // principal point x [px]
  double cy = 0.0;        // principal point y [px]
  double baseline = 0.0;  // right camera centre along the left camera's +x [m], > 0
  int width = 0;          // image width [px]
  int height = 0;         // image height [px]

  // Points closer than this along the optical axis are refused [m].
  static constexpr double kMinDepth = 1e-3;

  Status Validate() const noexcept;

  bool InImage(double u, double v, double margin = 0.0) const noexcept {
    return u >= margin && v >= margin && u <= width - 1 - margin && v <= height - 1 - margin;
  }

  // Projects p (left camera frame). J (if given) = d(uL, vL, uR) / d(p).
  // Fails (outputs untouched) for a non-finite point (including one at infinity)
  // or one behind / too close to the camera.
  Status Project(const Vec3& p, Vec3* uvu, Mat3* J = nullptr) const noexcept {
    if (!p.allFinite()) {
      return Status(StatusCode::kInvalidArgument, "point is not finite (at infinity or NaN)");
    }
    if (!(p.z() > kMinDepth)) {
      return Status(StatusCode::kOutOfRange, "point is behind or too close to the camera");
    }
    const double iz = 1.0 / p.z();
    const double x = p.x() * iz, y = p.y() * iz, xr = (p.x() - baseline) * iz;
    *uvu = Vec3(fx * x + cx, fy * y + cy, fx * xr + cx);
    if (J != nullptr) {
      *J << fx * iz, 0.0, -fx * x * iz,  //
          0.0, fy * iz, -fy * y * iz,    //
          fx * iz, 0.0, -fx * xr * iz;
    }
    return Status::Ok();
  }

  // Projects a world point seen by a camera with pose T_cw (world -> camera), with
  // Jacobians under the left perturbation T_cw <- Exp(delta) T_cw (delta = [rho; phi]):
  //   d(p_c)/d(delta) = [I, -hat(p_c)],  d(p_c)/d(p_w) = R_cw.
  Status ProjectWorld(const SE3& T_cw, const Vec3& p_w, Vec3* uvu, Mat36* J_pose = nullptr,
                      Mat3* J_point = nullptr) const noexcept {
    const Vec3 p_c = T_cw * p_w;
    Mat3 J;
    SWBA_RETURN_IF_ERROR(Project(p_c, uvu, &J));
    if (J_pose != nullptr) {
      J_pose->block<3, 3>(0, 0) = J;
      J_pose->block<3, 3>(0, 3) = -J * Hat(p_c);
    }
    if (J_point != nullptr) *J_point = J * T_cw.rotation().Matrix();
    return Status::Ok();
  }

  // Inverse of Project for a stereo observation: the point in the left camera frame.
  // Fails for a non-positive disparity (uL - uR): the point would be at or past infinity.
  Status Triangulate(const Vec3& uvu, Vec3* p) const noexcept {
    if (!uvu.allFinite()) return Status(StatusCode::kInvalidArgument, "observation is not finite");
    const double d = uvu.x() - uvu.z();
    if (!(d > 0.0)) {
      return Status(StatusCode::kOutOfRange, "disparity is not positive (point at infinity)");
    }
    const double z = fx * baseline / d;
    *p = Vec3((uvu.x() - cx) * z / fx, (uvu.y() - cy) * z / fy, z);
    return Status::Ok();
  }
};

inline Status StereoPinhole::Validate() const noexcept {
  const double v[5] = {fx, fy, cx, cy, baseline};
  for (int i = 0; i < 5; ++i) {
    if (!std::isfinite(v[i])) {
      return Status(StatusCode::kInvalidArgument, "must be finite", "stereo_pinhole", i);
    }
  }
  if (!(fx > 0.0)) return Status(StatusCode::kOutOfRange, "must be > 0", "fx");
  if (!(fy > 0.0)) return Status(StatusCode::kOutOfRange, "must be > 0", "fy");
  if (!(baseline > 0.0)) return Status(StatusCode::kOutOfRange, "must be > 0 [m]", "baseline");
  if (width <= 0 || height <= 0) {
    return Status(StatusCode::kOutOfRange, "image size must be positive", "resolution");
  }
  if (!(cx >= 0.0 && cx <= width)) return Status(StatusCode::kOutOfRange, "outside the image", "cx");
  if (!(cy >= 0.0 && cy <= height)) {
    return Status(StatusCode::kOutOfRange, "outside the image", "cy");
  }
  return Status::Ok();
}

}  // namespace swba
