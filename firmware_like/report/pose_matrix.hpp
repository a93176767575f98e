// Poses as 3x4 matrices [A | t], the form KITTI pose files store (12 numbers per line, row
// major), and a read-only array that holds either such matrices or SE3 poses.
//
// Why not SE3 everywhere: a KITTI file rounds every element to about 7 significant digits,
// so its A is a rotation only to ~1e-7. The public KITTI evaluation tools invert the 4x4
// matrix as it is read, and the trace-based rotation error of a frame-to-frame step
// (~1e-3 rad, so (trace - 1) / 2 = 1 - 5e-7) is about as sensitive to that 1e-7 as to the
// motion itself: projected onto SO(3) first, the KITTI 09/10 examples of
// tests/test_odometry_reference.cpp read a frame-to-frame rotation error 0.3 to 1.2 %
// higher and a sub-sequence rotation error up to 4e-5 off. The metrics therefore work on
// these matrices and invert A as a general 3x3 matrix; an SE3 input gives an exact
// rotation, where that inverse is its transpose to rounding.
#pragma once

#include <cstddef>

#include "estimator/geometry/se3.hpp"

namespace swba::report {

using Mat34 = Eigen::Matrix<double, 3, 4>;

// [R | t] of an SE3.
Mat34 ToMat34(const SE3& T) noexcept;
// The identity [I | 0].
Mat34 IdentityMat34() noexcept;
// a * b of the 4x4 matrices [a; 0 0 0 1] [b; 0 0 0 1].
Mat34 Compose(const Mat34& a, const Mat34& b) noexcept;
// a^-1 = [A^-1 | -A^-1 t], A inverted as a general 3x3 matrix (not assumed orthonormal).
Mat34 InverseAffine(const Mat34& a) noexcept;
// a^-1 * b: b seen from a.
Mat34 Between(const Mat34& a, const Mat34& b) noexcept;
bool FiniteMat34(const Mat34& a) noexcept;

// The KITTI devkit's rotation error of a pose error E [rad]:
// acos(clamp((E00 + E11 + E22 - 1) / 2, -1, 1)). Loses precision below ~1e-7 rad.
double TraceAngle(const Mat34& E) noexcept;
// The rotation angle of E's 3x3 block [rad], accurate near 0 and up to pi:
// atan2(|vee(A - A^T)| / 2, (trace(A) - 1) / 2) (equal to |Log(R)| for a rotation R).
double RotationAngle(const Mat34& E) noexcept;

// n poses T_wc, stored as SE3 or as Mat34 (never both): a view, it copies nothing.
class PoseArray {
 public:
  PoseArray() noexcept = default;
  PoseArray(const SE3* poses, std::size_t n) noexcept : se3_(poses), n_(n) {}
  PoseArray(const Mat34* poses, std::size_t n) noexcept : mat_(poses), n_(n) {}

  std::size_t size() const noexcept { return n_; }
  // True when n poses are there to read (n = 0 counts as valid).
  bool valid() const noexcept { return n_ == 0 || se3_ != nullptr || mat_ != nullptr; }
  // Pose i as [A | t] (i < size()).
  Mat34 operator[](std::size_t i) const noexcept;
  Vec3 Position(std::size_t i) const noexcept;
  bool Finite(std::size_t i) const noexcept;

 private:
  const SE3* se3_ = nullptr;
  const Mat34* mat_ = nullptr;
  std::size_t n_ = 0;
};

}  // namespace swba::report
