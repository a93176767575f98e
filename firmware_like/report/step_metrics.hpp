// Frame-to-frame diagnostics and the closure error (docs/evaluation.md, "Steps and closure").
//
// A step is the motion between two consecutive frames i-1 -> i. Against ground truth:
//   translation ratio  |p^e_i - p^e_{i-1}| / |p^g_i - p^g_{i-1}|     (1 = the right scale)
//   rotation error     angle( (R^g_{i-1}^T R^g_i)^T (R^e_{i-1}^T R^e_i) )   [deg]
// The ratio is left out when the true step is shorter than StepConfig::min_true_step_m
// (standing still: a ratio of noise over nothing). Without ground truth:
//   closure = 100 |p_{n-1} - p_0| / sum_i |p_i - p_{i-1}|   [%] of one trajectory's own path,
// which is 0 for an estimate that returns exactly to its start (a palindrome playback).
//
// Nothing here allocates; medians reorder a caller's scratch. Results are never NaN: an
// empty summary has a count of 0 (the run report prints such figures as null).
#pragma once

#include <cstddef>

#include "common/status.hpp"
#include "estimator/geometry/se3.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::report {

struct StepConfig {
  double min_true_step_m = 0.01;  // true steps shorter than this get no translation ratio [m]
};

struct StepError {
  double trans_ratio = 0.0;  // |estimated step| / |true step|, valid when has_ratio
  bool has_ratio = false;
  double rot_err_deg = 0.0;  // rotation error of the step [deg]
};

// One step from the poses at i-1 (prev) and i. Non-finite input gives has_ratio = false
// and a non-finite rot_err_deg: check the poses first (ValidateTrajectory) where it matters.
StepError ComputeStepError(const SE3& est_prev, const SE3& est, const SE3& gt_prev, const SE3& gt,
                           const StepConfig& cfg) noexcept;

struct StepStats {
  std::size_t steps = 0;          // steps summarised (rotation error)
  std::size_t ratio_steps = 0;    // of them, steps with a translation ratio
  double ratio_mean = 0.0;        // over ratio_steps (0 when there is none)
  double ratio_median = 0.0;      // the middle value; the mean of the two middle ones for an even count
  double rot_err_mean_deg = 0.0;  // over steps [deg]
};

// Summarises per-step errors (e.g. the ones a run recorded per frame). Non-finite values
// are left out. scratch: at least n doubles.
Status SummariseSteps(const StepError* steps, std::size_t n, double* scratch, std::size_t scratch_size,
                      StepStats* out) noexcept;

// The n - 1 steps of a trajectory (validated as ValidateTrajectory does). scratch: at
// least MetricsScratchSize(n) doubles.
Status ComputeStepStats(const TrajectorySpan& traj, const StepConfig& cfg, double* scratch, std::size_t scratch_size,
                        StepStats* out) noexcept;

struct ClosureResult {
  double distance_m = 0.0;     // |p_{n-1} - p_0| [m]
  double path_length_m = 0.0;  // sum of |p_i - p_{i-1}| [m]
  double pct = 0.0;            // 100 distance / path, valid when measured
  bool measured = false;       // false for fewer than 2 poses or no motion (path 0)
};

// The closure error of one trajectory (no ground truth needed). kInvalidArgument for null
// poses or a non-finite position (with its index).
Status ComputeClosure(const SE3* poses, std::size_t n, ClosureResult* out) noexcept;

}  // namespace swba::report
