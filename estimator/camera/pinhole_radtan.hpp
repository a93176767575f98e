// Pinhole camera with radial-tangential (Brown-Conrady, 4 coefficients) distortion,
// as calibrated for EuRoC's cameras. Used by the front-end to rectify raw images.
//
// Normalised coordinates m = (x, y) = (X/Z, Y/Z), r^2 = x^2 + y^2:
//   x_d = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y
//   u = fx x_d + cx,  v = fy y_d + cy
#pragma once

#include <cmath>

#include "common/status.hpp"
#include "estimator/geometry/types.hpp"

namespace swba {

struct PinholeRadTan {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // [px]
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;  // distortion (dimensionless)
  int width = 0, height = 0;                      // [px]

  static constexpr int kMaxUndistortIterations = 20;
  static constexpr double kMinDepth = 1e-6;  // [m]

  // Distorts normalised coordinates; J (if given) = d(m_d) / d(m).
  Vec2 Distort(const Vec2& m, Mat2* J = nullptr) const noexcept {
    const double x = m.x(), y = m.y();
    const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
    const Vec2 d(x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x2),
                 y * radial + p1 * (r2 + 2.0 * y2) + 2.0 * p2 * xy);
    if (J != nullptr) {
      const double dradial = 2.0 * k1 + 4.0 * k2 * r2;  // d(radial)/d(r2) * 2
      (*J)(0, 0) = radial + x * dradial * x + 2.0 * p1 * y + 6.0 * p2 * x;
      (*J)(0, 1) = x * dradial * y + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 0) = y * dradial * x + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 1) = radial + y * dradial * y + 6.0 * p1 * y + 2.0 * p2 * x;
    }
    return d;
  }

  // Inverts Distort by Gauss-Newton from m = m_d, at most kMaxUndistortIterations.
  // Fails when it does not converge to 1e-12 (far outside the calibrated field).
  Status Undistort(const Vec2& m_d, Vec2* m) const noexcept {
    if (!m_d.allFinite()) return Status(StatusCode::kInvalidArgument, "point is not finite");
    Vec2 x = m_d;
    for (int it = 0; it < kMaxUndistortIterations; ++it) {
      Mat2 J;
      const Vec2 r = Distort(x, &J) - m_d;
      if (r.squaredNorm() < 1e-24) {
        *m = x;
        return Status::Ok();
      }
      const double det = J.determinant();
      if (!(std::fabs(det) > 1e-12)) break;
      x -= J.inverse() * r;
      if (!x.allFinite()) break;
    }
    return Status(StatusCode::kNumericalFailure, "undistortion did not converge");
  }

  // p in the camera frame -> pixel; J (if given) = d(u, v) / d(p).
  Status Project(const Vec3& p, Vec2* uv, Eigen::Matrix<double, 2, 3>* J = nullptr) const noexcept {
    if (!p.allFinite()) return Status(StatusCode::kInvalidArgument, "point is not finite");
    if (!(p.z() > kMinDepth)) {
      return Status(StatusCode::kOutOfRange, "point is behind or too close to the camera");
    }
    const double iz = 1.0 / p.z();
    const Vec2 m(p.x() * iz, p.y() * iz);
    Mat2 Jd;
    const Vec2 d = Distort(m, &Jd);
    *uv = Vec2(fx * d.x() + cx, fy * d.y() + cy);
    if (J != nullptr) {
      Eigen::Matrix<double, 2, 3> Jm;
      Jm << iz, 0.0, -m.x() * iz, 0.0, iz, -m.y() * iz;
      Mat2 K;
      K << fx, 0.0, 0.0, fy;
      *J = K * Jd * Jm;
    }
    return Status::Ok();
  }

  // Pixel -> undistorted normalised coordinates (a ray direction (x, y, 1)).
  Status Unproject(const Vec2& uv, Vec2* m) const noexcept {
    return Undistort(Vec2((uv.x() - cx) / fx, (uv.y() - cy) / fy), m);
  }

  Status Validate() const noexcept {
    const double v[8] = {fx, fy, cx, cy, k1, k2, p1, p2};
    for (int i = 0; i < 8; ++i) {
      if (!std::isfinite(v[i])) {
        return Status(StatusCode::kInvalidArgument, "must be finite", i < 4 ? "intrinsics" : "distortion_coefficients", i < 4 ? i : i - 4);
      }
    }
    if (!(fx > 0.0)) return Status(StatusCode::kOutOfRange, "focal length must be > 0", "intrinsics", 0);
    if (!(fy > 0.0)) return Status(StatusCode::kOutOfRange, "focal length must be > 0", "intrinsics", 1);
    if (width <= 0 || height <= 0) {
      return Status(StatusCode::kOutOfRange, "image size must be positive", "resolution");
    }
    if (!(cx >= 0.0 && cx <= width)) {
      return Status(StatusCode::kOutOfRange, "principal point outside the image", "intrinsics", 2);
    }
    if (!(cy >= 0.0 && cy <= height)) {
      return Status(StatusCode::kOutOfRange, "principal point outside the image", "intrinsics", 3);
    }
    return Status::Ok();
  }
};

}  // namespace swba
