// Step diagnostics and the closure error (firmware_like/report/step_metrics.hpp) on
// synthetic trajectories with known answers; degenerate inputs; no allocation.
#include <cmath>
#include <limits>
#include <vector>

#include "firmware_like/report/step_metrics.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

SE3 At(double x, double y = 0.0, double z = 0.0, double yaw_deg = 0.0) {
  return SE3(SO3::Exp(Vec3(0.0, 0.0, yaw_deg * kDegToRad)), Vec3(x, y, z));
}

StepStats Stats(const std::vector<SE3>& est, const std::vector<SE3>& gt, const StepConfig& cfg = StepConfig{}) {
  REQUIRE(est.size() == gt.size());
  std::vector<double> scratch(MetricsScratchSize(gt.size()));
  TrajectorySpan s;
  s.est = est.data();
  s.gt = gt.data();
  s.n = gt.size();
  StepStats out;
  REQUIRE_OK(ComputeStepStats(s, cfg, scratch.data(), scratch.size(), &out));
  return out;
}

ClosureResult Closure(const std::vector<SE3>& poses) {
  ClosureResult c;
  REQUIRE_OK(ComputeClosure(poses.data(), poses.size(), &c));
  return c;
}

}  // namespace

TEST_CASE("steps: an estimate at 1.1x the true scale reads a ratio of 1.1 on every step, no rotation error") {
  std::vector<SE3> gt, est;
  for (int i = 0; i < 12; ++i) {
    const Vec3 p(1.2 * i, 0.1 * std::sin(i), 0.05 * i);  // KITTI-like steps of about 1.2 m
    const SO3 R = SO3::Exp(Vec3(0.0, 0.02 * i, 0.01 * i));
    gt.emplace_back(R, p);
    est.emplace_back(R, 1.1 * p + Vec3(3.0, -2.0, 1.0));  // another origin: steps do not care
  }
  const StepStats s = Stats(est, gt);
  CHECK(s.steps == 11);
  CHECK(s.ratio_steps == 11);
  CHECK(s.ratio_mean == Approx(1.1).epsilon(1e-12));
  CHECK(s.ratio_median == Approx(1.1).epsilon(1e-12));
  CHECK(s.rot_err_mean_deg == Approx(0.0).margin(1e-9));
}

TEST_CASE("steps: known ratios give their mean and median (odd and even counts)") {
  // True steps of 1 m along x; estimated steps of 0.5, 1, 2, 4 m (and 3 m for the odd case).
  std::vector<SE3> gt = {At(0), At(1), At(2), At(3), At(4)};
  std::vector<SE3> est = {At(0), At(0.5), At(1.5), At(3.5), At(7.5)};
  StepStats s = Stats(est, gt);
  CHECK(s.ratio_steps == 4);
  CHECK(s.ratio_mean == Approx(1.875));
  CHECK(s.ratio_median == Approx(1.5));  // the mean of the middle two (1 and 2)
  gt.push_back(At(5));
  est.push_back(At(10.5));
  s = Stats(est, gt);
  CHECK(s.ratio_steps == 5);
  CHECK(s.ratio_mean == Approx(2.1));
  CHECK(s.ratio_median == Approx(2.0));
  // Backwards along the same line (a reversed playback): the ratio is a ratio of lengths.
  const StepError back = ComputeStepError(At(5), At(3), At(5), At(4), StepConfig{});
  REQUIRE(back.has_ratio);
  CHECK(back.trans_ratio == Approx(2.0));
}

TEST_CASE("steps: an extra 2 degrees of yaw per step reads 2 degrees of rotation error") {
  std::vector<SE3> gt, est;
  for (int i = 0; i < 8; ++i) {
    gt.push_back(At(i, 0, 0, 5.0 * i));
    est.push_back(At(i, 0, 0, 7.0 * i));
  }
  const StepStats s = Stats(est, gt);
  CHECK(s.steps == 7);
  CHECK(s.rot_err_mean_deg == Approx(2.0).epsilon(1e-9));
  CHECK(s.ratio_mean == Approx(1.0));
  // A rotation error in roll is measured the same way (angle of the relative error).
  const SE3 a(SO3::Exp(Vec3(3.0 * kDegToRad, 0.0, 0.0)), Vec3(1, 0, 0));
  const StepError e = ComputeStepError(At(0), a, At(0), At(1), StepConfig{});
  CHECK(e.rot_err_deg == Approx(3.0).epsilon(1e-9));
}

TEST_CASE("steps: true steps below the minimum get no ratio, standing still has none at all") {
  std::vector<SE3> gt = {At(0), At(0.005), At(0.010), At(1.010)};  // 5 mm, 5 mm, 1 m
  std::vector<SE3> est = {At(0), At(0.5), At(0.6), At(1.8)};
  StepStats s = Stats(est, gt);
  CHECK(s.steps == 3);
  CHECK(s.ratio_steps == 1);
  CHECK(s.ratio_mean == Approx(1.2));
  StepConfig none;
  none.min_true_step_m = 0.0;  // every moving step counts, a zero step never divides
  s = Stats(est, gt, none);
  CHECK(s.ratio_steps == 3);
  const std::vector<SE3> still(5, At(2));
  s = Stats(still, still);
  CHECK(s.steps == 4);
  CHECK(s.ratio_steps == 0);
  CHECK(s.ratio_mean == 0.0);
  CHECK(s.ratio_median == 0.0);
  CHECK(Stats({At(1)}, {At(1)}).steps == 0);
}

TEST_CASE("steps: summarising recorded per-step errors, non-finite values are left out") {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<StepError> steps(5);
  const double ratios[5] = {0.9, 1.1, nan, 1.0, 3.0};
  const double rots[5] = {0.1, 0.3, 0.2, nan, 0.4};
  for (int i = 0; i < 5; ++i) {
    steps[static_cast<std::size_t>(i)].trans_ratio = ratios[i];
    steps[static_cast<std::size_t>(i)].has_ratio = i != 1;  // step 1 had no ratio
    steps[static_cast<std::size_t>(i)].rot_err_deg = rots[i];
  }
  std::vector<double> scratch(5);
  StepStats s;
  swba::alloc_guard::NoAllocScope scope;
  const Status st = SummariseSteps(steps.data(), steps.size(), scratch.data(), scratch.size(), &s);
  REQUIRE_NO_ALLOCATIONS(scope);
  REQUIRE_OK(st);
  CHECK(s.ratio_steps == 3);  // 0.9, 1.0, 3.0
  CHECK(s.ratio_mean == Approx(4.9 / 3.0));
  CHECK(s.ratio_median == Approx(1.0));
  CHECK(s.steps == 4);
  CHECK(s.rot_err_mean_deg == Approx(0.25));
  REQUIRE_OK(SummariseSteps(nullptr, 0, nullptr, 0, &s));
  CHECK(s.steps == 0);
  CHECK(SummariseSteps(steps.data(), 5, scratch.data(), 4, &s).code() == StatusCode::kInvalidArgument);
  CHECK(SummariseSteps(nullptr, 2, scratch.data(), 5, &s).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("closure: a palindrome returns to 0 %, a straight line reads 100 %, the gap of a loop reads its share") {
  // Out and back along a line, the turning frame once: closure 0.
  ClosureResult c = Closure({At(0), At(1), At(2), At(3), At(2), At(1), At(0)});
  CHECK(c.measured);
  CHECK(c.path_length_m == Approx(6.0));
  CHECK(c.distance_m == Approx(0.0).margin(1e-12));
  CHECK(c.pct == Approx(0.0).margin(1e-12));
  // Straight: the end is the whole path away.
  c = Closure({At(0), At(1), At(2), At(3)});
  CHECK(c.pct == Approx(100.0));
  // A square of 4 m sides that ends 0.2 m short of its start: 0.2 / 15.8.
  c = Closure({At(0), At(4), At(4, 4), At(0, 4), At(0, 0.2)});
  CHECK(c.path_length_m == Approx(15.8));
  CHECK(c.distance_m == Approx(0.2));
  CHECK(c.pct == Approx(100.0 * 0.2 / 15.8));
  // A palindrome whose return leg comes back 0.1 m off over 8 m of path: 1.25 %.
  c = Closure({At(0), At(2), At(4), At(2, 0.05), At(0, 0.1)});
  CHECK(c.distance_m == Approx(0.1));
  CHECK(c.pct == Approx(100.0 * 0.1 / c.path_length_m));
  // Orientation does not enter.
  c = Closure({At(0, 0, 0, 0), At(1, 0, 0, 90), At(0, 0, 0, 180)});
  CHECK(c.pct == Approx(0.0).margin(1e-12));
}

TEST_CASE("closure: fewer than two poses or no motion is not measured, bad input is an error") {
  ClosureResult c = Closure({});
  CHECK_FALSE(c.measured);
  CHECK(c.pct == 0.0);
  c = Closure({At(3)});
  CHECK_FALSE(c.measured);
  c = Closure({At(3), At(3), At(3)});
  CHECK_FALSE(c.measured);
  CHECK(c.path_length_m == 0.0);
  const std::vector<SE3> bad = {At(0), At(std::numeric_limits<double>::quiet_NaN()), At(2)};
  const Status s = ComputeClosure(bad.data(), bad.size(), &c);
  CHECK(s.code() == StatusCode::kInvalidArgument);
  CHECK(s.index() == 1);
  CHECK(ComputeClosure(nullptr, 2, &c).code() == StatusCode::kInvalidArgument);
  CHECK(ComputeClosure(bad.data(), 1, nullptr).code() == StatusCode::kInvalidArgument);
  // And it does not allocate.
  const std::vector<SE3> line = {At(0), At(1), At(2)};
  swba::alloc_guard::NoAllocScope scope;
  const Status st = ComputeClosure(line.data(), line.size(), &c);
  REQUIRE_NO_ALLOCATIONS(scope);
  REQUIRE_OK(st);
}
