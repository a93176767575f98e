// The factors of the window bundle adjustment and their residuals/Jacobians.
//
// Residual conventions (all whitened: divided by their sigma, so costs are chi-square-like):
//  * Reprojection (stereo):  r = (pi(T_cw X) - z) / sigma_px,  z = (uL, vL, uR)   [3 rows]
//    Reprojection (mono):    the first two rows of the same                       [2 rows]
//    Jacobians under T_cw <- Exp(d) T_cw and X <- X + dX (see StereoPinhole::ProjectWorld).
//  * Relative pose (motion model, external odometry):
//      E = Z_ab^-1 * T_a * T_b^-1 with T_a = T_{c_a w}, so T_a T_b^-1 = T_{c_a c_b};
//      r = L * Log(E),  L the 6x6 square-root information (upper triangular);
//      dr/dd_a = L J_l^-1(Log E) Ad_{Z^-1},  dr/dd_b = -L J_l^-1(Log E) Ad_E.
//  * Pose prior from marginalization (PosePriorView in problem.hpp).
//  * Camera-frame point prior (CameraPointPrior below): a carried observation.
#pragma once

#include <cstdint>

#include "estimator/geometry/se3.hpp"

namespace swba {

struct BaObservation {
  std::uint32_t pose = 0;      // index into the problem's poses
  std::uint32_t landmark = 0;  // index into the problem's landmarks
  Vec3 z = Vec3::Zero();       // (uL, vL, uR) [px]; uR ignored for mono
  bool stereo = true;          // false: mono (uL, vL) only
  bool active = true;          // false: excluded (flagged outlier / rejected)
};

struct RelativePoseFactor {
  std::uint32_t a = 0, b = 0;        // pose indices
  SE3 T_ab;                          // measured T_{c_a c_b}
  Mat6 sqrt_info = Mat6::Identity(); // L, upper triangular: cost 0.5 |L Log(E)|^2
  bool active = true;

  // Residual and (optionally) Jacobians w.r.t. left perturbations of T_a and T_b.
  Vec6 Evaluate(const SE3& T_a, const SE3& T_b, Mat6* J_a = nullptr,
                Mat6* J_b = nullptr) const noexcept {
    const SE3 Zinv = T_ab.Inverse();
    const SE3 E = Zinv * T_a * T_b.Inverse();
    const Vec6 e = E.Log();
    if (J_a != nullptr || J_b != nullptr) {
      const Mat6 Jli = SE3::LeftJacobianInverse(e);
      if (J_a != nullptr) *J_a = sqrt_info * Jli * Zinv.Adjoint();
      if (J_b != nullptr) *J_b = -sqrt_info * Jli * E.Adjoint();
    }
    return sqrt_info * e;
  }
};

// A Gaussian on a landmark's position in one pose's camera frame, p = T_cw X:
//   cost = 0.5 d^T H d + b^T d,   d = T_cw X - p0.
// The window uses it to carry the information of observations by keyframes that left
// (marginalize mode, window.carry_observations): such an observation, a quadratic in the
// leaving camera's frame, is moved into the frame of a keyframe still in the window through
// their relative pose (docs/estimator.md, "Carried observations"). It touches one pose and
// one landmark, like a reprojection factor: the solver adds it to that observation's blocks.
struct CameraPointPrior {
  Mat3 H = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  Vec3 p0 = Vec3::Zero();
  std::uint32_t pose = 0;  // the problem's pose (in the window's pool: the keyframe id)
  bool active = false;

  double Cost(const Vec3& p_c) const noexcept {
    const Vec3 d = p_c - p0;
    return 0.5 * d.dot(H * d) + b.dot(d);
  }
  Vec3 Gradient(const Vec3& p_c) const noexcept { return H * (p_c - p0) + b; }
};

// Sqrt-information of independent sigmas: translation [m] then rotation [rad].
inline Mat6 SqrtInfoFromSigmas(double sigma_t, double sigma_r) noexcept {
  Mat6 L = Mat6::Zero();
  for (int i = 0; i < 3; ++i) {
    L(i, i) = 1.0 / sigma_t;
    L(i + 3, i + 3) = 1.0 / sigma_r;
  }
  return L;
}

}  // namespace swba
