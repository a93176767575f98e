// BaProblem: a view of one bundle adjustment problem (window or batch) for the solver.
// It owns nothing: the window (or an offline tool) owns the arrays and keeps them alive.
#pragma once

#include <cstdint>

#include "estimator/ba/factors.hpp"
#include "estimator/ba/robust_loss.hpp"
#include "estimator/camera/stereo_pinhole.hpp"

namespace swba {

// A dense Gaussian prior on a set of poses, from marginalization (docs/estimator.md):
//   cost = 0.5 dx^T H dx + b^T dx,   dx_i = Log(T_i * T0_i^-1)  (T_i = Exp(dx_i) T0_i)
// T0 are the first estimates (FEJ): the prior's Jacobian w.r.t. a left perturbation of T_i
// is taken at T0, where it is the identity, and T0 never moves while the pose is in the prior.
struct PosePriorView {
  std::uint32_t num_poses = 0;
  const std::uint32_t* pose_index = nullptr;  // problem pose of each prior block
  const SE3* linearization_point = nullptr;   // T0 of each prior block
  const double* H = nullptr;                  // 6n x 6n, column-major, symmetric PSD
  const double* b = nullptr;                  // 6n
};

struct BaProblem {
  // Poses T_cw (world -> camera). fixed[i] != 0 holds pose i constant (gauge, Konolige window).
  SE3* poses = nullptr;
  const std::uint8_t* pose_fixed = nullptr;
  std::uint32_t num_poses = 0;
  // Landmarks: world points [m].
  Vec3* landmarks = nullptr;
  std::uint32_t num_landmarks = 0;
  // Observations grouped by landmark (CSR) and, within a landmark, by increasing pose:
  // landmark j owns observations [landmark_begin[j], landmark_begin[j + 1]).
  BaObservation* observations = nullptr;
  std::uint32_t num_observations = 0;
  const std::uint32_t* landmark_begin = nullptr;
  const RelativePoseFactor* relative = nullptr;
  std::uint32_t num_relative = 0;
  PosePriorView prior;
  // Optional: one CameraPointPrior per landmark (null: none); an active one acts on
  // landmark j seen from pose point_prior[j].pose, which must be one of j's observations.
  const CameraPointPrior* point_prior = nullptr;

  StereoPinhole camera;
  double sigma_px = 1.0;  // reprojection noise [px]
  RobustLoss loss;
};

}  // namespace swba
