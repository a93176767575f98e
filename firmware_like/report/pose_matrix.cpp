#include "firmware_like/report/pose_matrix.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace swba::report {

Mat34 ToMat34(const SE3& T) noexcept {
  Mat34 m;
  m.leftCols<3>() = T.rotation().Matrix();
  m.col(3) = T.translation();
  return m;
}

Mat34 IdentityMat34() noexcept {
  Mat34 m = Mat34::Zero();
  m.leftCols<3>().setIdentity();
  return m;
}

Mat34 Compose(const Mat34& a, const Mat34& b) noexcept {
  Mat34 m;
  m.leftCols<3>() = a.leftCols<3>() * b.leftCols<3>();
  m.col(3) = a.leftCols<3>() * b.col(3) + a.col(3);
  return m;
}

Mat34 InverseAffine(const Mat34& a) noexcept {
  // Eigen's fixed-size 3x3 inverse: the adjugate over the determinant. A pose's A is
  // always far from singular (|det| ~ 1); a singular one gives non-finite numbers, which
  // the callers' checks of their inputs rule out beforehand.
  const Mat3 inv = a.leftCols<3>().inverse();
  Mat34 m;
  m.leftCols<3>() = inv;
  m.col(3) = -(inv * a.col(3));
  return m;
}

Mat34 Between(const Mat34& a, const Mat34& b) noexcept { return Compose(InverseAffine(a), b); }

bool FiniteMat34(const Mat34& a) noexcept { return a.allFinite(); }

double TraceAngle(const Mat34& E) noexcept {
  const double d = 0.5 * (E(0, 0) + E(1, 1) + E(2, 2) - 1.0);
  return std::acos(std::max(std::min(d, 1.0), -1.0));
}

double RotationAngle(const Mat34& E) noexcept {
  const Vec3 w(E(2, 1) - E(1, 2), E(0, 2) - E(2, 0), E(1, 0) - E(0, 1));
  const double c = 0.5 * (E(0, 0) + E(1, 1) + E(2, 2) - 1.0);
  return std::atan2(0.5 * w.norm(), c);
}

Mat34 PoseArray::operator[](std::size_t i) const noexcept {
  return se3_ != nullptr ? ToMat34(se3_[i]) : mat_[i];
}

Vec3 PoseArray::Position(std::size_t i) const noexcept {
  return se3_ != nullptr ? se3_[i].translation() : Vec3(mat_[i].col(3));
}

bool PoseArray::Finite(std::size_t i) const noexcept {
  if (se3_ != nullptr) {
    return se3_[i].translation().allFinite() && se3_[i].rotation().quaternion().coeffs().allFinite();
  }
  return mat_[i].allFinite();
}

}  // namespace swba::report
