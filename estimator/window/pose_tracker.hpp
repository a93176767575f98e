// Pose-only tracking: the pose of a frame between keyframes, solved against the window's
// landmarks (held fixed) and a motion-model prior on the predicted pose.
//
//   cost(T) = 0.5 sum_k rho(|pi(T X_k) - z_k|^2 / sigma^2) + 0.5 |L Log(T T_pred^-1)|^2
//
// Levenberg-Marquardt on the 6x6 normal equations, left perturbation T <- Exp(d) T.
#pragma once

#include <cstdint>

#include "estimator/ba/robust_loss.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba {

struct TrackingObservation {
  Vec3 X = Vec3::Zero();  // landmark in the world [m]
  Vec3 z = Vec3::Zero();  // (uL, vL, uR) [px]
  bool stereo = true;
  bool inlier = true;     // set by the chi-square gate after the solve
  double chi2 = 0.0;      // ... from this chi-square at the solved pose (infinity: does not project)
};

struct PoseTrackerOptions {
  int max_iterations = 10;
  double sigma_px = 1.0;
  RobustLoss loss{LossType::kHuber, 1.0};
  double chi2_stereo = 7.815;  // 95% of chi-square, 3 dof
  double chi2_mono = 5.991;    // 95%, 2 dof
};

struct PoseTrackerResult {
  int iterations = 0;
  std::uint32_t inliers = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  // Information of the inlier observations alone (no prior) at the final pose, in the
  // tangent of the update T <- Exp(delta) T: how well the images pin each direction.
  Mat6 info_obs = Mat6::Zero();
};

// Refines *T_cw (world -> camera) in place, starting from the prediction T_pred with prior
// square-root information L_pred. Flags each observation's `inlier` by the chi-square gate.
PoseTrackerResult TrackPose(const StereoPinhole& cam, TrackingObservation* obs, std::uint32_t n,
                            const SE3& T_pred, const Mat6& L_pred, const PoseTrackerOptions& o,
                            SE3* T_cw) noexcept;

// Whitened squared reprojection error of one observation; false when behind the camera.
bool ReprojectionChi2(const StereoPinhole& cam, const SE3& T_cw, const Vec3& X, const Vec3& z,
                      bool stereo, double sigma_px, double* chi2) noexcept;

}  // namespace swba
