// Trajectory evaluation against ground truth: SE(3) alignment (Umeyama/Horn, no scale),
// ATE, RPE over fixed time or distance, and KITTI-style translational drift.
// Definitions, equations and the choices behind them: docs/evaluation.md.
//
// Input: estimated and ground-truth camera-to-world poses T_wc already associated
// one-to-one (same index = same timestamp), with their timestamps [ns].
//
// Memory: nothing here allocates. The functions that need per-pose working memory (the
// ground truth's cumulative path length) take it from the caller (`scratch`, at least
// MetricsScratchSize(n) doubles), so they can run on buffers sized at Init.
// Results are never NaN: an input that contains a non-finite pose or decreasing
// timestamps is an error (kInvalidArgument with the offending index); a metric without
// any segment to evaluate reports 0 with a segment count of 0.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba::report {

struct TrajectorySpan {
  const std::int64_t* t_ns = nullptr;  // [ns], non-decreasing; may be null when no metric needs time
  const SE3* est = nullptr;            // estimated T_wc
  const SE3* gt = nullptr;             // ground-truth T_wc
  std::size_t n = 0;
};

// Doubles of scratch the metrics need for n poses.
constexpr std::size_t MetricsScratchSize(std::size_t n) noexcept { return n; }

// Checks pointers, finiteness of every pose (and that timestamps, if given, do not
// decrease). Errors name the array ("estimate", "ground_truth", "timestamps") and index.
Status ValidateTrajectory(const TrajectorySpan& traj) noexcept;

// Sum of the distances between consecutive positions [m] (0 for n < 2).
double PathLength(const SE3* poses, std::size_t n) noexcept;

// ---- Alignment and ATE ----

struct Alignment {
  // Rigid transform from the estimate's world frame to the ground truth's world frame:
  // aligned estimate T_wc = T_gt_est * T_wc_est. Minimises sum |R p_est + t - p_gt|^2.
  SE3 T_gt_est;
  // Rank of the positions' cross-covariance (singular values above 1e-9 of the largest):
  // 3 or 2 = unique rotation; 1 (colinear) or 0 (one point): a minimiser, not unique.
  int rank = 0;
  bool degenerate() const noexcept { return rank < 2; }
};

// Umeyama (1991) without scale, i.e. Horn's absolute orientation. n >= 1.
Status AlignSE3(const TrajectorySpan& traj, Alignment* out) noexcept;

struct AteResult {
  double rmse_m = 0.0;            // after alignment: sqrt(mean |R p_est + t - p_gt|^2)
  double max_m = 0.0;             // after alignment
  double unaligned_rmse_m = 0.0;  // sqrt(mean |p_est - p_gt|^2), both in their own world frames
};
// ATE with a given alignment (e.g. from AlignSE3). n >= 1.
Status ComputeAte(const TrajectorySpan& traj, const SE3& T_gt_est, AteResult* out) noexcept;

// ---- Relative pose error ----

enum class SegmentKind : std::uint8_t { kTime, kDistance };

struct RpeConfig {
  SegmentKind kind = SegmentKind::kTime;
  double delta_s = 1.0;   // segment duration for kTime [s]
  double delta_m = 10.0;  // segment ground-truth path length for kDistance [m]
  std::size_t step = 1;   // start frames 0, step, 2 step, ...
  // A segment whose actual length (time or distance) exceeds delta by more than this
  // factor (a gap in the data) is skipped rather than compared with the others.
  double max_overshoot = 1.5;
  // Segments shorter than this on the ground truth are left out of trans_pct [m].
  double min_pct_length_m = 0.01;
};

struct RpeResult {
  SegmentKind kind = SegmentKind::kTime;
  double delta = 0.0;         // [s] or [m], as configured
  std::size_t pairs = 0;      // segments evaluated
  std::size_t skipped = 0;    // segments skipped for overshoot (gaps)
  std::size_t pct_pairs = 0;  // segments that entered trans_pct
  double trans_rmse_m = 0.0;  // sqrt(mean |trans(E)|^2) [m]
  double trans_pct = 0.0;     // mean of 100 |trans(E)| / L_gt over pct_pairs [%]
  double rot_rmse_deg = 0.0;  // sqrt(mean angle(E)^2) [deg]
  // mean of angle(E) / segment: [deg/s] for kTime, [deg/m] for kDistance
  double rot_deg_per_unit = 0.0;
};

// E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j), j the first frame at or beyond delta
// after i. kTime needs traj.t_ns. scratch: MetricsScratchSize(n) doubles.
Status ComputeRpe(const TrajectorySpan& traj, const RpeConfig& cfg, double* scratch,
                  std::size_t scratch_size, RpeResult* out) noexcept;

// ---- KITTI drift ----

constexpr std::size_t kMaxDriftLengths = 16;

struct DriftConfig {
  std::size_t step = 1;  // start frames 0, step, 2 step, ... (the devkit uses 10 at 10 Hz)
  // Segment lengths: fractions of the ground truth's path length (default) or metres.
  bool lengths_are_fractions = true;
  double lengths[kMaxDriftLengths] = {0.1, 0.2, 0.3, 0.4, 0.5};
  std::size_t n_lengths = 5;

  // The devkit's own setting: 100, 200, ..., 800 m, every 10th frame.
  static DriftConfig Kitti() noexcept;
};

struct DriftResult {
  std::size_t segments = 0;    // (start frame, length) pairs evaluated
  double trans_pct = 0.0;      // mean of 100 |trans(E)| / L [%]
  double rot_deg_per_m = 0.0;  // mean of angle(E) / L [deg/m]
  // Per segment length (in metres, after resolving fractions).
  std::size_t n_lengths = 0;
  double length_m[kMaxDriftLengths] = {};
  std::size_t length_segments[kMaxDriftLengths] = {};
  double length_trans_pct[kMaxDriftLengths] = {};
};

// The KITTI odometry devkit's evaluation (evaluate_odometry.cpp: trajectoryDistances,
// lastFrameFromSegmentLength, calcSequenceErrors), without any global alignment.
// scratch: MetricsScratchSize(n) doubles.
Status ComputeKittiDrift(const TrajectorySpan& traj, const DriftConfig& cfg, double* scratch,
                         std::size_t scratch_size, DriftResult* out) noexcept;

// ---- Everything at once ----

struct MetricsConfig {
  RpeConfig rpe;
  DriftConfig drift;
};

struct TrajectoryMetrics {
  std::size_t poses = 0;
  double path_length_m = 0.0;  // ground truth
  Alignment alignment;
  AteResult ate;
  RpeResult rpe;
  DriftResult drift;
};

// Validates, aligns, and computes ATE, RPE and drift. n >= 1.
Status ComputeTrajectoryMetrics(const TrajectorySpan& traj, const MetricsConfig& cfg,
                                double* scratch, std::size_t scratch_size,
                                TrajectoryMetrics* out) noexcept;

// Angle of a rotation [rad] as the devkit computes it: acos(clamp((trace(R) - 1) / 2)).
double KittiRotationError(const SE3& pose_error) noexcept;

}  // namespace swba::report
