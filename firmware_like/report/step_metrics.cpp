#include "firmware_like/report/step_metrics.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

namespace swba::report {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

int IndexOf(std::size_t i) noexcept {
  return i > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(i);
}

// The median of v[0..m) (reorders v): the middle element, or the mean of the two middle
// ones for an even m. Two nth_element passes: O(m), no allocation.
double MedianInPlace(double* v, std::size_t m) noexcept {
  if (m == 0) return 0.0;
  const std::size_t hi = m / 2;
  std::nth_element(v, v + hi, v + m);
  const double upper = v[hi];
  if (m % 2 == 1) return upper;
  // After nth_element every element before hi is <= v[hi]: the lower middle is their maximum.
  const double lower = *std::max_element(v, v + hi);
  return 0.5 * (lower + upper);
}

// Accumulates one step into the running sums; ratios go to scratch.
struct StepAccumulator {
  double* ratios;
  std::size_t ratio_count = 0, rot_count = 0;
  double ratio_sum = 0.0, rot_sum = 0.0;

  void Add(const StepError& e) noexcept {
    if (std::isfinite(e.rot_err_deg)) {
      rot_sum += e.rot_err_deg;
      ++rot_count;
    }
    if (e.has_ratio && std::isfinite(e.trans_ratio)) {
      ratios[ratio_count++] = e.trans_ratio;
      ratio_sum += e.trans_ratio;
    }
  }
  StepStats Finish() noexcept {
    StepStats s;
    s.steps = rot_count;
    s.ratio_steps = ratio_count;
    s.rot_err_mean_deg = rot_count > 0 ? rot_sum / static_cast<double>(rot_count) : 0.0;
    s.ratio_mean = ratio_count > 0 ? ratio_sum / static_cast<double>(ratio_count) : 0.0;
    s.ratio_median = MedianInPlace(ratios, ratio_count);
    return s;
  }
};

}  // namespace

StepError ComputeStepError(const SE3& est_prev, const SE3& est, const SE3& gt_prev, const SE3& gt,
                           const StepConfig& cfg) noexcept {
  StepError e;
  const double true_step = (gt.translation() - gt_prev.translation()).norm();
  const double est_step = (est.translation() - est_prev.translation()).norm();
  if (std::isfinite(true_step) && std::isfinite(est_step) && true_step >= cfg.min_true_step_m && true_step > 0.0) {
    e.trans_ratio = est_step / true_step;
    e.has_ratio = true;
  }
  const SO3 rel_gt = gt_prev.rotation().Inverse() * gt.rotation();
  const SO3 rel_est = est_prev.rotation().Inverse() * est.rotation();
  e.rot_err_deg = (rel_gt.Inverse() * rel_est).Log().norm() * kRadToDeg;
  return e;
}

Status SummariseSteps(const StepError* steps, std::size_t n, double* scratch, std::size_t scratch_size,
                      StepStats* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "steps");
  if (n > 0 && steps == nullptr) return Status(StatusCode::kInvalidArgument, "no steps", "steps");
  if (n > 0 && (scratch == nullptr || scratch_size < n)) {
    return Status(StatusCode::kInvalidArgument, "scratch smaller than n", "scratch");
  }
  StepAccumulator acc{scratch};
  for (std::size_t i = 0; i < n; ++i) acc.Add(steps[i]);
  *out = acc.Finish();
  return Status::Ok();
}

Status ComputeStepStats(const TrajectorySpan& traj, const StepConfig& cfg, double* scratch, std::size_t scratch_size,
                        StepStats* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "steps");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  if (scratch == nullptr || scratch_size < MetricsScratchSize(traj.n)) {
    return Status(StatusCode::kInvalidArgument, "scratch smaller than MetricsScratchSize(n)", "scratch");
  }
  StepAccumulator acc{scratch};
  for (std::size_t i = 1; i < traj.n; ++i) {
    acc.Add(ComputeStepError(traj.est[i - 1], traj.est[i], traj.gt[i - 1], traj.gt[i], cfg));
  }
  *out = acc.Finish();
  return Status::Ok();
}

Status ComputeClosure(const SE3* poses, std::size_t n, ClosureResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "closure");
  if (n > 0 && poses == nullptr) return Status(StatusCode::kInvalidArgument, "no poses", "estimate");
  ClosureResult r;
  for (std::size_t i = 0; i < n; ++i) {
    if (!poses[i].translation().allFinite()) {
      return Status(StatusCode::kInvalidArgument, "non-finite position", "estimate", IndexOf(i));
    }
    if (i > 0) r.path_length_m += (poses[i].translation() - poses[i - 1].translation()).norm();
  }
  if (n >= 2) r.distance_m = (poses[n - 1].translation() - poses[0].translation()).norm();
  r.measured = n >= 2 && r.path_length_m > 0.0;
  r.pct = r.measured ? 100.0 * r.distance_m / r.path_length_m : 0.0;
  *out = r;
  return Status::Ok();
}

}  // namespace swba::report
