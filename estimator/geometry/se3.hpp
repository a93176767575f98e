// SE(3): rigid transforms T = [R t; 0 1] with exp/log, adjoint and Jacobians.
//
// Conventions (docs/conventions.md):
//  - tangent vector xi = [rho; phi] (translation part first, as in Sophus), 6x1;
//  - Exp(xi) = [Exp(phi), J_l(phi) rho; 0 1];
//  - perturbations on the LEFT: T <- Exp(delta) * T, so for p' = T p the derivative
//    of p' w.r.t. delta is [I, -hat(p')];
//  - naming: T_ab maps coordinates in frame b to frame a (p_a = T_ab * p_b).
// Jacobians after Barfoot, "State Estimation for Robotics", section 7.1.5.
#pragma once

#include <cmath>

#include "estimator/geometry/so3.hpp"

namespace swba {

class SE3 {
 public:
  SE3() noexcept : t_(Vec3::Zero()) {}
  SE3(const SO3& r, const Vec3& t) noexcept : r_(r), t_(t) {}
  // From a 4x4 (or top 3x4) matrix; the rotation block is projected onto SO(3).
  static SE3 FromMatrix(const Mat4& m) noexcept {
    return SE3(SO3::FromMatrix(m.block<3, 3>(0, 0)), m.block<3, 1>(0, 3));
  }

  static SE3 Exp(const Vec6& xi) noexcept {
    const Vec3 rho = xi.head<3>();
    const Vec3 phi = xi.tail<3>();
    return SE3(SO3::Exp(phi), SO3::LeftJacobian(phi) * rho);
  }
  Vec6 Log() const noexcept {
    const Vec3 phi = r_.Log();
    Vec6 xi;
    xi.head<3>() = SO3::LeftJacobianInverse(phi) * t_;
    xi.tail<3>() = phi;
    return xi;
  }

  SE3 Inverse() const noexcept {
    const SO3 ri = r_.Inverse();
    return SE3(ri, -(ri * t_));
  }
  SE3 operator*(const SE3& o) const noexcept { return SE3(r_ * o.r_, r_ * o.t_ + t_); }
  Vec3 operator*(const Vec3& p) const noexcept { return r_ * p + t_; }

  const SO3& rotation() const noexcept { return r_; }
  const Vec3& translation() const noexcept { return t_; }
  Mat4 Matrix() const noexcept {
    Mat4 m = Mat4::Identity();
    m.block<3, 3>(0, 0) = r_.Matrix();
    m.block<3, 1>(0, 3) = t_;
    return m;
  }

  // Ad_T = [R hat(t) R; 0 R] for xi = [rho; phi]:  T Exp(xi) T^-1 = Exp(Ad_T xi).
  Mat6 Adjoint() const noexcept {
    const Mat3 R = r_.Matrix();
    Mat6 a;
    a.block<3, 3>(0, 0) = R;
    a.block<3, 3>(0, 3) = Hat(t_) * R;
    a.block<3, 3>(3, 0).setZero();
    a.block<3, 3>(3, 3) = R;
    return a;
  }

  // Exp(xi + d) ~= Exp(J_l(xi) d) * Exp(xi);  J_l = [J Q; 0 J] (Barfoot eq. 7.85).
  static Mat6 LeftJacobian(const Vec6& xi) noexcept {
    const Vec3 phi = xi.tail<3>();
    const Mat3 J = SO3::LeftJacobian(phi);
    Mat6 out;
    out.block<3, 3>(0, 0) = J;
    out.block<3, 3>(0, 3) = QBlock(xi.head<3>(), phi);
    out.block<3, 3>(3, 0).setZero();
    out.block<3, 3>(3, 3) = J;
    return out;
  }
  // [J^-1, -J^-1 Q J^-1; 0, J^-1]
  static Mat6 LeftJacobianInverse(const Vec6& xi) noexcept {
    const Vec3 phi = xi.tail<3>();
    const Mat3 Ji = SO3::LeftJacobianInverse(phi);
    Mat6 out;
    out.block<3, 3>(0, 0) = Ji;
    out.block<3, 3>(0, 3) = -Ji * QBlock(xi.head<3>(), phi) * Ji;
    out.block<3, 3>(3, 0).setZero();
    out.block<3, 3>(3, 3) = Ji;
    return out;
  }
  static Mat6 RightJacobian(const Vec6& xi) noexcept { return LeftJacobian(-xi); }
  static Mat6 RightJacobianInverse(const Vec6& xi) noexcept { return LeftJacobianInverse(-xi); }

 private:
  // Q(rho, phi) of Barfoot eq. 7.86, with Taylor coefficients below SO3::kSmallAngle.
  static Mat3 QBlock(const Vec3& rho, const Vec3& phi) noexcept {
    const double t2 = phi.squaredNorm();
    const double t = std::sqrt(t2);
    const Mat3 P = Hat(phi);
    const Mat3 Rh = Hat(rho);
    double c1, c2, c3;
    if (t < SO3::kSmallAngle) {
      c1 = 1.0 / 6.0 - t2 / 120.0;
      c2 = 1.0 / 24.0 - t2 / 720.0;
      c3 = 1.0 / 120.0 - t2 / 2520.0;
    } else {
      const double s = std::sin(t), c = std::cos(t);
      c1 = (t - s) / (t2 * t);
      c2 = (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2);
      c3 = (2.0 * t - 3.0 * s + t * c) / (2.0 * t2 * t2 * t);
    }
    const Mat3 PR = P * Rh;
    const Mat3 RP = Rh * P;
    const Mat3 PRP = PR * P;
    return 0.5 * Rh + c1 * (PR + RP + PRP) + c2 * (P * PR + RP * P - 3.0 * PRP) +
           c3 * (PRP * P + P * PRP);
  }

  SO3 r_;
  Vec3 t_;
};

}  // namespace swba
