// The estimator's pose and covariance in the frames a flight controller reads from MAVLink
// ODOMETRY: the body (FRD: x forward, y right, z down) in a local frame (NED, or FRD when
// the heading is not known), with the orientation's uncertainty as roll, pitch and yaw.
//
// Frames. The estimator gives T_wc (left camera, x right / y down / z forward, to its world
// w). The configured extrinsic T_bc (mavlink.T_body_camera) maps camera coordinates into the
// body's. The local frame L is the body at the first published pose, so that the first
// pose is the origin with zero roll, pitch and yaw:
//   T_Lw = (T_wc(0) T_bc^-1)^-1,   T_Lb = T_Lw T_wc T_bc^-1.
// (The estimator's world is continuous over its re-initialisations, so L does not move;
// the reset_counter tells the receiver when the estimate may have jumped.)
//
// Covariance. The estimator's covariance is over the left perturbation of the camera pose
// T_cw = Exp(d) T_cw_bar, d = [rho; phi] in camera coordinates (docs/estimator.md). With
// T_wc = T_wc_bar Exp(-d):
//   T_Lb = T_Lb_bar T_bc Exp(-d) T_bc^-1 = T_Lb_bar Exp(e),   e = -Ad(T_bc) d,
// a right perturbation of the body pose, in body coordinates. To first order the position
// moves by R_Lb e_rho and the attitude by e_phi in the body, and the ZYX Euler angles
// (R_Lb = Rz(yaw) Ry(pitch) Rx(roll)) by E e_phi, E the inverse of the matrix that maps
// Euler angle rates to body rates:
//       [1  sin(r) tan(p)   cos(r) tan(p)]
//   E = [0  cos(r)         -sin(r)       ]
//       [0  sin(r)/cos(p)   cos(r)/cos(p)]
// so Sigma_mav = G Sigma G^T, G = blockdiag(R_Lb, E) (-Ad(T_bc)). E is singular at pitch
// +-90 degrees; there the covariance is reported unknown. Tests: test_mavlink.cpp checks G
// against finite differences of the pose and of its Euler angles.
#pragma once

#include "estimator/geometry/se3.hpp"

namespace swba::mavlink {

// ZYX Euler angles (roll, pitch, yaw) [rad] of R = Rz(yaw) Ry(pitch) Rx(roll).
Vec3 EulerZyx(const Mat3& R) noexcept;

// The body pose in the local frame: T_Lb = T_Lw T_wc T_bc^-1.
SE3 BodyInLocal(const SE3& T_local_world, const SE3& T_wc, const SE3& T_body_camera) noexcept;

// The local frame of a run whose first camera pose is T_wc0: the body there.
SE3 LocalFrameAt(const SE3& T_wc0, const SE3& T_body_camera) noexcept;

// G of the header: from the camera pose's left perturbation d to (x, y, z, roll, pitch,
// yaw) of the body in the local frame. False at pitch +-90 degrees (within 1e-6 of cos = 0).
bool PoseCovarianceJacobian(const SE3& T_local_body, const SE3& T_body_camera, Mat6* G) noexcept;

// Sigma_mav = G cov G^T; false (out untouched) where G is not defined or cov not finite.
bool ToMavlinkPoseCovariance(const Mat6& cov_camera, const SE3& T_local_body, const SE3& T_body_camera,
                             Mat6* out) noexcept;

// The 21 elements of the upper triangle, row-major (MAVLink's pose_covariance layout).
void PackUpperTriangle(const Mat6& m, float out[21]) noexcept;

}  // namespace swba::mavlink
