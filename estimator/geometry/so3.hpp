// SO(3): rotations as unit quaternions, with exp/log and the Jacobians of exp.
//
// Conventions (docs/conventions.md): a rotation vector phi in R^3, Exp(phi) =
// exp(hat(phi)); perturbations are applied on the LEFT, R <- Exp(delta) * R.
// Left Jacobian J_l(phi):  Exp(phi + d) ~= Exp(J_l(phi) d) * Exp(phi)
// Right Jacobian J_r(phi): Exp(phi + d) ~= Exp(phi) * Exp(J_r(phi) d),  J_r(phi) = J_l(-phi)
// (Barfoot, "State Estimation for Robotics", eqs. 7.77-7.89.)
#pragma once

#include <cmath>

#include "estimator/geometry/types.hpp"

namespace swba {

// hat(v) * w == v.cross(w)
inline Mat3 Hat(const Vec3& v) noexcept {
  Mat3 m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}
inline Vec3 Vee(const Mat3& m) noexcept { return Vec3(m(2, 1), m(0, 2), m(1, 0)); }

class SO3 {
 public:
  // Below this angle (rad) the closed forms are replaced by their Taylor series:
  // the series' first dropped term is ~theta^4 / 5040 < 1e-19 there.
  static constexpr double kSmallAngle = 1e-4;

  SO3() noexcept : q_(1.0, 0.0, 0.0, 0.0) {}
  // Normalises q; q and -q are the same rotation.
  static SO3 FromQuaternion(const Quat& q) noexcept {
    SO3 r;
    r.q_ = q.normalized();
    return r;
  }
  // Projects M onto the nearest rotation (polar decomposition via SVD), so that
  // rounded matrices from text files become exact rotations.
  static SO3 FromMatrix(const Mat3& m) noexcept;

  static SO3 Exp(const Vec3& phi) noexcept {
    const double theta_sq = phi.squaredNorm();
    const double theta = std::sqrt(theta_sq);
    double w, s;  // q = [cos(theta/2), sin(theta/2)/theta * phi]
    if (theta < kSmallAngle) {
      w = 1.0 - theta_sq / 8.0;
      s = 0.5 - theta_sq / 48.0;
    } else {
      w = std::cos(0.5 * theta);
      s = std::sin(0.5 * theta) / theta;
    }
    SO3 r;
    r.q_ = Quat(w, s * phi.x(), s * phi.y(), s * phi.z());
    r.q_.normalize();
    return r;
  }

  // Returns phi with |phi| in [0, pi]. Uses atan2 on the quaternion, which stays
  // accurate both near 0 and near pi (where acos of the trace would not).
  Vec3 Log() const noexcept {
    Quat q = q_;
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // pick the hemisphere with angle <= pi
    const Vec3 v = q.vec();
    const double n = v.norm();
    const double w = q.w();
    double scale;
    if (n < kSmallAngle * 0.5) {
      // 2 atan(n / w) / n = (2 / w) (1 - n^2 / (3 w^2) + ...)
      scale = 2.0 / w * (1.0 - n * n / (3.0 * w * w));
    } else {
      scale = 2.0 * std::atan2(n, w) / n;
    }
    return scale * v;
  }

  SO3 Inverse() const noexcept {
    SO3 r;
    r.q_ = q_.conjugate();
    return r;
  }
  SO3 operator*(const SO3& other) const noexcept {
    SO3 r;
    r.q_ = q_ * other.q_;
    r.q_.normalize();
    return r;
  }
  Vec3 operator*(const Vec3& p) const noexcept { return q_ * p; }

  Mat3 Matrix() const noexcept { return q_.toRotationMatrix(); }
  const Quat& quaternion() const noexcept { return q_; }
  // Ad_R = R: R Exp(d) R^T = Exp(R d).
  Mat3 Adjoint() const noexcept { return Matrix(); }

  // J_l(phi) = I + (1 - cos t)/t^2 hat(phi) + (t - sin t)/t^3 hat(phi)^2
  static Mat3 LeftJacobian(const Vec3& phi) noexcept {
    const double t2 = phi.squaredNorm();
    const double t = std::sqrt(t2);
    const Mat3 P = Hat(phi);
    double a, b;
    if (t < kSmallAngle) {
      a = 0.5 - t2 / 24.0;
      b = 1.0 / 6.0 - t2 / 120.0;
    } else {
      a = (1.0 - std::cos(t)) / t2;
      b = (t - std::sin(t)) / (t2 * t);
    }
    return Mat3::Identity() + a * P + b * P * P;
  }
  // J_l^-1(phi) = I - 1/2 hat(phi) + (1/t^2 - cot(t/2) / (2t)) hat(phi)^2; finite up to
  // t = pi (it is singular only at t = 2 pi, beyond the range of Log()).
  static Mat3 LeftJacobianInverse(const Vec3& phi) noexcept {
    const double t2 = phi.squaredNorm();
    const double t = std::sqrt(t2);
    const Mat3 P = Hat(phi);
    double c;
    if (t < kSmallAngle) {
      c = 1.0 / 12.0 + t2 / 720.0;
    } else {
      c = 1.0 / t2 - std::cos(0.5 * t) / (2.0 * t * std::sin(0.5 * t));
    }
    return Mat3::Identity() - 0.5 * P + c * P * P;
  }
  static Mat3 RightJacobian(const Vec3& phi) noexcept { return LeftJacobian(-phi); }
  static Mat3 RightJacobianInverse(const Vec3& phi) noexcept {
    return LeftJacobianInverse(-phi);
  }

 private:
  Quat q_;
};

}  // namespace swba

#include <Eigen/SVD>

namespace swba {
inline SO3 SO3::FromMatrix(const Mat3& m) noexcept {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0.0) {
    Mat3 u = svd.matrixU();
    u.col(2) = -u.col(2);
    r = u * svd.matrixV().transpose();
  }
  return FromQuaternion(Quat(r));
}
}  // namespace swba
