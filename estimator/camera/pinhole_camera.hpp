// A raw pinhole camera with lens distortion, as calibrated by Kalibr, OpenCV or the EuRoC
// tools. The front-end rectifies its images into a StereoPinhole pair at Init
// (estimator/frontend/rectifier.hpp); nothing downstream sees the distortion.
//
// Normalised coordinates m = (x, y) = (X/Z, Y/Z), r^2 = x^2 + y^2. Two distortion models:
//
// kRadTan: radial-tangential (Brown-Conrady; Kalibr `radtan`, EuRoC `radial-tangential`,
// OpenCV's default model with 4, 5 or 8 coefficients k1 k2 p1 p2 [k3 [k4 k5 k6]]):
//   a = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
//   x_d = x a + 2 p1 x y + p2 (r^2 + 2 x^2)
//   y_d = y a + p1 (r^2 + 2 y^2) + 2 p2 x y
// With k3..k6 = 0 (the 4-coefficient files) the denominator is 1 and the code path is the
// plain polynomial one.
//
// kEquidistant: Kannala-Brandt equidistant fisheye (Kalibr `equidistant`/`pinhole-equi`,
// EuRoC `equidistant`, OpenCV's cv::fisheye), coefficients k1 k2 k3 k4 (p1 = p2 = 0):
//   theta = atan(r),  theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
//   (x_d, y_d) = (theta_d / r) (x, y)
//
// Both: u = fx x_d + cx,  v = fy y_d + cy.
#pragma once

#include <cmath>

#include "common/status.hpp"
#include "estimator/geometry/types.hpp"

namespace swba {

enum class DistortionModel : unsigned char { kRadTan, kEquidistant };

struct PinholeCamera {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // [px]
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0;  // radtan: k1 k2 p1 p2; equidistant: k1 k2 (p = 0)
  int width = 0, height = 0;                      // [px]
  DistortionModel model = DistortionModel::kRadTan;
  double k3 = 0.0, k4 = 0.0;  // radtan: OpenCV's k3 and rational k4; equidistant: k3 k4
  double k5 = 0.0, k6 = 0.0;  // radtan: OpenCV's rational k5 k6; equidistant: unused (0)

  static constexpr int kMaxUndistortIterations = 20;
  static constexpr double kMinDepth = 1e-6;  // [m]
  static constexpr double kHalfPi = 1.5707963267948966;

  // Distorts normalised coordinates; J (if given) = d(m_d) / d(m).
  Vec2 Distort(const Vec2& m, Mat2* J = nullptr) const noexcept {
    if (model == DistortionModel::kEquidistant) return DistortEquidistant(m, J);
    if (k3 != 0.0 || k4 != 0.0 || k5 != 0.0 || k6 != 0.0) return DistortRational(m, J);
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

  // Inverts Distort from m = m_d, at most kMaxUndistortIterations: Gauss-Newton in 2-D for
  // radtan, Newton on theta in 1-D for equidistant. Fails when it does not converge to
  // 1e-12 (far outside the calibrated field) or, for equidistant, when theta leaves
  // [0, pi/2) (no pinhole ray) or the polynomial folds back (d theta_d / d theta <= 0).
  Status Undistort(const Vec2& m_d, Vec2* m) const noexcept {
    if (!m_d.allFinite()) return Status(StatusCode::kInvalidArgument, "point is not finite");
    if (model == DistortionModel::kEquidistant) return UndistortEquidistant(m_d, m);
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

  // Errors name the calibration field: "intrinsics" (fx fy cx cy) or
  // "distortion_coefficients" with the index in the model's own order (radtan: k1 k2 p1 p2
  // k3 k4 k5 k6; equidistant: k1 k2 k3 k4).
  Status Validate() const noexcept {
    const bool equi = model == DistortionModel::kEquidistant;
    const double v[12] = {fx, fy, cx, cy, k1, k2, equi ? k3 : p1, equi ? k4 : p2,
                          equi ? p1 : k3, equi ? p2 : k4, k5, k6};
    for (int i = 0; i < 12; ++i) {
      if (!std::isfinite(v[i])) {
        return Status(StatusCode::kInvalidArgument, "must be finite", i < 4 ? "intrinsics" : "distortion_coefficients", i < 4 ? i : i - 4);
      }
    }
    if (equi && (p1 != 0.0 || p2 != 0.0 || k5 != 0.0 || k6 != 0.0)) {
      return Status(StatusCode::kInvalidArgument, "the equidistant model has 4 coefficients k1..k4",
                    "distortion_coefficients", 4);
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

 private:
  // theta_d(theta) and d(theta_d)/d(theta) of the equidistant model.
  void ThetaD(double theta, double* theta_d, double* dtheta_d) const noexcept {
    const double t2 = theta * theta;
    const double t4 = t2 * t2, t6 = t4 * t2, t8 = t4 * t4;
    *theta_d = theta * (1.0 + k1 * t2 + k2 * t4 + k3 * t6 + k4 * t8);
    *dtheta_d = 1.0 + 3.0 * k1 * t2 + 5.0 * k2 * t4 + 7.0 * k3 * t6 + 9.0 * k4 * t8;
  }

  // m_d = s m with s = theta_d / r; J = s I + (ds/dr / r) m m^T, where
  // ds/dr = (theta_d'(theta) / (1 + r^2) - s) / r. At r -> 0, s -> 1 and J -> I.
  Vec2 DistortEquidistant(const Vec2& m, Mat2* J) const noexcept {
    const double r = m.norm();
    if (r < 1e-10) {
      if (J != nullptr) J->setIdentity();
      return m;
    }
    const double theta = std::atan(r);
    double theta_d = 0.0, dtheta_d = 0.0;
    ThetaD(theta, &theta_d, &dtheta_d);
    const double s = theta_d / r;
    if (J != nullptr) {
      const double ds_dr = (dtheta_d / (1.0 + r * r) - s) / r;
      *J = s * Mat2::Identity() + (ds_dr / r) * (m * m.transpose());
    }
    return s * m;
  }

  Status UndistortEquidistant(const Vec2& m_d, Vec2* m) const noexcept {
    const double theta_d = m_d.norm();
    if (theta_d < 1e-10) {
      *m = m_d;
      return Status::Ok();
    }
    double theta = theta_d;
    for (int it = 0; it < kMaxUndistortIterations; ++it) {
      double f = 0.0, df = 0.0;
      ThetaD(theta, &f, &df);
      f -= theta_d;
      if (std::fabs(f) < 1e-12) {
        if (!(theta >= 0.0 && theta < kHalfPi - 1e-6) || !(df > 0.0)) break;
        *m = (std::tan(theta) / theta_d) * m_d;
        return Status::Ok();
      }
      if (!(df > 1e-12)) break;
      theta -= f / df;
      if (!std::isfinite(theta)) break;
    }
    return Status(StatusCode::kNumericalFailure, "undistortion did not converge");
  }

  // The rational radial term a = num / den and its derivative (see the file comment).
  Vec2 DistortRational(const Vec2& m, Mat2* J) const noexcept {
    const double x = m.x(), y = m.y();
    const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const double r4 = r2 * r2, r6 = r4 * r2;
    const double num = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
    const double den = 1.0 + k4 * r2 + k5 * r4 + k6 * r6;
    const double a = num / den;
    const Vec2 d(x * a + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x2),
                 y * a + p1 * (r2 + 2.0 * y2) + 2.0 * p2 * xy);
    if (J != nullptr) {
      const double dnum = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;  // d(num)/d(r2)
      const double dden = k4 + 2.0 * k5 * r2 + 3.0 * k6 * r4;
      const double da = 2.0 * (dnum * den - num * dden) / (den * den);  // d(a)/d(r2) * 2
      (*J)(0, 0) = a + x * da * x + 2.0 * p1 * y + 6.0 * p2 * x;
      (*J)(0, 1) = x * da * y + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 0) = y * da * x + 2.0 * p1 * x + 2.0 * p2 * y;
      (*J)(1, 1) = a + y * da * y + 6.0 * p1 * y + 2.0 * p2 * x;
    }
    return d;
  }
};

}  // namespace swba
