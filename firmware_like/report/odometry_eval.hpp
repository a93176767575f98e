// The odometry evaluation users compare on: the figures of the public KITTI evaluation tool
// kitti-odom-eval (Huangying-Zhan, eval_odom.py --align none|scale|6dof|7dof), computed by
// the metric functions of trajectory_metrics.hpp (docs/evaluation.md, "swba_eval").
//
//   1. both trajectories are expressed relative to their own first pose: the estimate's
//      first pose and the ground truth at that pose's frame become the identity;
//   2. the estimate is aligned onto the ground truth (Align: none, scale, 6dof, 7dof) and
//      the alignment applied to every estimated pose;
//   3. on the aligned estimate: KITTI sub-sequence errors (100..800 m, every 10th frame),
//      ATE RMSE, and the RPE of frame f to frame f + delta (mean translation norm, mean
//      trace angle), plus the path length and the end-point error.
//
// Memory: nothing here allocates; the relative (and aligned) poses go to caller buffers,
// which hold them afterwards for plots.
#pragma once

#include <cstddef>

#include "common/status.hpp"
#include "firmware_like/report/pose_matrix.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::report {

struct OdometryConfig {
  AlignMode align = AlignMode::kNone;           // kitti-odom-eval's --align (none by default)
  std::size_t rpe_delta_frames = 1;             // RPE from frame f to f + delta, >= 1
  DriftConfig subsequences = DriftConfig::Kitti();  // 100..800 m, every 10th frame
};

struct OdometryMetrics {
  std::size_t gt_frames = 0;    // ground-truth frames
  std::size_t est_poses = 0;    // estimated poses (each at one frame)
  Alignment alignment;          // onto the relative ground truth, from the relative estimate
  DriftResult subsequences;     // on the aligned estimate
  double t_err_pct = 0.0;       // subsequences.trans_pct [%]
  double r_err_deg_per_100m = 0.0;  // 100 subsequences.rot_deg_per_m [deg/100 m]
  AteResult ate;                // rmse_m after the alignment; unaligned_rmse_m before it
  RpeResult rpe;                // kFrames, delta = rpe_delta_frames
  double path_length_m = 0.0;   // ground truth from the first to the last estimated frame
  double end_error_m = 0.0;     // |p_est - p_gt| at the last estimated pose, aligned [m]
  double end_error_pct = 0.0;   // 100 end_error_m / path_length_m (0 without a path) [%]
};

// gt_work: >= poses.gt.size() matrices, receives the relative ground truth (every frame);
// est_work: >= poses.est.size(), receives the relative, aligned estimate;
// scratch: >= MetricsScratchSize(poses.gt.size()) doubles.
Status EvaluateOdometry(const AssociatedPoses& poses, const OdometryConfig& cfg, Mat34* gt_work,
                        std::size_t gt_work_size, Mat34* est_work, std::size_t est_work_size,
                        double* scratch, std::size_t scratch_size, OdometryMetrics* out) noexcept;

}  // namespace swba::report
