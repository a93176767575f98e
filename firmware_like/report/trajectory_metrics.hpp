// Trajectory evaluation against ground truth: alignment (none, scale, SE(3) or Sim(3),
// Umeyama), ATE, RPE over a number of frames, a time or a distance, and the KITTI
// benchmark's sub-sequence errors. Definitions, equations, the public tools each one
// matches and the choices behind them: docs/evaluation.md.
//
// Input: estimated and ground-truth camera-to-world poses T_wc, either associated
// one-to-one (TrajectorySpan: same index = same timestamp [ns]) or by frame
// (AssociatedPoses: every ground-truth frame, and for each estimated pose the frame it
// belongs to, as a KITTI result file with missing frames). Every metric has one
// implementation, on AssociatedPoses; the TrajectorySpan functions call it.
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
#include "firmware_like/report/pose_matrix.hpp"

namespace swba::report {

struct TrajectorySpan {
  const std::int64_t* t_ns = nullptr;  // [ns], non-decreasing; may be null when no metric needs time
  const SE3* est = nullptr;            // estimated T_wc
  const SE3* gt = nullptr;             // ground-truth T_wc
  std::size_t n = 0;
};

// Ground truth and estimate associated by frame: est[k] belongs to ground-truth frame
// Frame(k). The frames of the estimate increase strictly; frames of the ground truth
// without an estimate are allowed (they still count in the ground truth's path length).
struct AssociatedPoses {
  PoseArray gt;                        // every ground-truth frame, in order
  PoseArray est;                       // the estimated poses
  const std::size_t* frame = nullptr;  // per estimated pose; null: est[k] is frame k
  const std::int64_t* t_ns = nullptr;  // per estimated pose [ns]; only time RPE needs it

  std::size_t Frame(std::size_t k) const noexcept { return frame != nullptr ? frame[k] : k; }
  // The estimated pose of ground-truth frame f, or kNoPose (O(log n)).
  std::size_t EstimateAt(std::size_t f) const noexcept;
  static constexpr std::size_t kNoPose = static_cast<std::size_t>(-1);
};
// The one-to-one case as AssociatedPoses (no frame map).
AssociatedPoses Associate(const TrajectorySpan& traj) noexcept;

// Doubles of scratch the metrics need for n ground-truth frames.
constexpr std::size_t MetricsScratchSize(std::size_t n) noexcept { return n; }

// Checks pointers, finiteness of every pose (and that timestamps, if given, do not
// decrease). Errors name the array ("estimate", "ground_truth", "timestamps") and index.
Status ValidateTrajectory(const TrajectorySpan& traj) noexcept;
// The same for associated poses, plus: at least one estimated pose, and frames strictly
// increasing and inside the ground truth ("frame", index).
Status ValidateAssociated(const AssociatedPoses& poses) noexcept;

// Sum of the distances between consecutive positions [m] (0 for n < 2).
double PathLength(const SE3* poses, std::size_t n) noexcept;

// ---- Alignment and ATE ----

// What the alignment may change: nothing; one scale factor on the estimate's positions
// (least squares, no rotation or translation); a rigid transform (Umeyama without scale,
// "6dof"); a similarity (Umeyama with scale, "7dof").
enum class AlignMode : std::uint8_t { kNone, kScale, kSE3, kSim3 };
// "none", "scale", "6dof", "7dof" (the names of kitti-odom-eval's --align).
const char* AlignModeName(AlignMode mode) noexcept;
// Parses those names; false for anything else.
bool ParseAlignMode(const char* name, AlignMode* out) noexcept;

struct Alignment {
  AlignMode mode = AlignMode::kSE3;
  // Rigid transform from the estimate's world frame to the ground truth's world frame,
  // applied after the scale: aligned estimate T_wc = T_gt_est * [R_wc, scale * p_wc].
  // Minimises sum |scale R p_est + t - p_gt|^2 over what the mode may change.
  SE3 T_gt_est;
  double scale = 1.0;
  // Rank of the positions' cross-covariance (singular values above 1e-9 of the largest):
  // 3 or 2 = unique rotation; 1 (colinear) or 0 (one point): a minimiser, not unique.
  // kNone: 3; kScale: 1, or 0 when every estimated position is the origin.
  int rank = 0;
  // A rotation was to be found and is not unique.
  bool degenerate() const noexcept {
    return (mode == AlignMode::kSE3 || mode == AlignMode::kSim3) && rank < 2;
  }
};

// Umeyama (1991) without scale, i.e. Horn's absolute orientation. n >= 1.
Status AlignSE3(const TrajectorySpan& traj, Alignment* out) noexcept;
// Any mode, over the positions of the estimated poses and of their frames.
Status Align(const AssociatedPoses& poses, AlignMode mode, Alignment* out) noexcept;
// The aligned estimate of one pose: [R A, R (scale t) + t_align].
Mat34 ApplyAlignment(const Alignment& a, const Mat34& T_wc) noexcept;

struct AteResult {
  double rmse_m = 0.0;            // after alignment: sqrt(mean |R p_est + t - p_gt|^2)
  double max_m = 0.0;             // after alignment
  double unaligned_rmse_m = 0.0;  // sqrt(mean |p_est - p_gt|^2), both in their own world frames
};
// ATE with a given alignment (e.g. from AlignSE3). n >= 1.
Status ComputeAte(const TrajectorySpan& traj, const SE3& T_gt_est, AteResult* out) noexcept;
// The same with a scale, for associated poses (unaligned_rmse_m compares them as given).
Status ComputeAte(const AssociatedPoses& poses, const Alignment& a, AteResult* out) noexcept;

// ---- Relative pose error ----

enum class SegmentKind : std::uint8_t { kTime, kDistance, kFrames };

struct RpeConfig {
  SegmentKind kind = SegmentKind::kTime;
  double delta_s = 1.0;   // segment duration for kTime [s]
  double delta_m = 10.0;  // segment ground-truth path length for kDistance [m]
  std::size_t delta_frames = 1;  // kFrames: frame f to frame f + delta_frames, both estimated
  std::size_t step = 1;   // start poses 0, step, 2 step, ... of the estimate
  // A segment whose actual length (time or distance) exceeds delta by more than this
  // factor (a gap in the data) is skipped rather than compared with the others. kFrames
  // skips a start whose end frame has no estimated pose.
  double max_overshoot = 1.5;
  // Segments shorter than this on the ground truth are left out of trans_pct [m].
  double min_pct_length_m = 0.01;
};

struct RpeResult {
  SegmentKind kind = SegmentKind::kTime;
  double delta = 0.0;         // [s], [m] or [frames], as configured
  std::size_t pairs = 0;      // segments evaluated
  std::size_t skipped = 0;    // segments skipped for overshoot (gaps) or a missing end frame
  std::size_t pct_pairs = 0;  // segments that entered trans_pct
  double trans_rmse_m = 0.0;  // sqrt(mean |trans(E)|^2) [m]
  double trans_mean_m = 0.0;  // mean |trans(E)| [m] (kitti-odom-eval's "RPE (m)")
  double trans_pct = 0.0;     // mean of 100 |trans(E)| / L_gt over pct_pairs [%]
  double rot_rmse_deg = 0.0;  // sqrt(mean angle(E)^2) [deg], angle = RotationAngle
  double rot_mean_deg = 0.0;  // mean TraceAngle(E) [deg] (kitti-odom-eval's "RPE (deg)")
  // mean of angle(E) / segment: [deg/s] for kTime, [deg/m] for kDistance, [deg/frame]
  // for kFrames (angle = RotationAngle)
  double rot_deg_per_unit = 0.0;
};

// E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j), j the first pose at or beyond delta
// after i. kTime needs traj.t_ns. scratch: MetricsScratchSize(n) doubles.
Status ComputeRpe(const TrajectorySpan& traj, const RpeConfig& cfg, double* scratch,
                  std::size_t scratch_size, RpeResult* out) noexcept;
// The same for associated poses; distances along every ground-truth frame.
// scratch: MetricsScratchSize(poses.gt.size()) doubles.
Status ComputeRpe(const AssociatedPoses& poses, const RpeConfig& cfg, double* scratch,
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
  std::size_t unmatched = 0;   // pairs left out: start or end frame without an estimated pose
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
// The same for associated poses: start frames 0, step, ... of the ground truth, path
// lengths along every ground-truth frame; a segment whose start or end frame has no
// estimated pose is left out (counted in `unmatched`), as kitti-odom-eval does.
// scratch: MetricsScratchSize(poses.gt.size()) doubles.
Status ComputeKittiDrift(const AssociatedPoses& poses, const DriftConfig& cfg, double* scratch,
                         std::size_t scratch_size, DriftResult* out) noexcept;

// ---- Everything at once ----

struct MetricsConfig {
  RpeConfig rpe;
  DriftConfig drift;                         // drift_pct of the run report
  DriftConfig kitti = DriftConfig::Kitti();  // t_err / r_err of the KITTI benchmark
};

struct TrajectoryMetrics {
  std::size_t poses = 0;
  double path_length_m = 0.0;  // ground truth
  Alignment alignment;
  AteResult ate;
  RpeResult rpe;
  DriftResult drift;
  DriftResult kitti;  // no segment before the path exceeds the shortest length (100 m)
};

// Validates, aligns, and computes ATE, RPE, drift and the KITTI errors. n >= 1.
Status ComputeTrajectoryMetrics(const TrajectorySpan& traj, const MetricsConfig& cfg,
                                double* scratch, std::size_t scratch_size,
                                TrajectoryMetrics* out) noexcept;

// Angle of a rotation [rad] as the devkit computes it: acos(clamp((trace(R) - 1) / 2)).
double KittiRotationError(const SE3& pose_error) noexcept;

// Sum of the distances between consecutive positions [m] (0 for fewer than 2).
double PathLength(const PoseArray& poses) noexcept;

}  // namespace swba::report
