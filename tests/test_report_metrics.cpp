// Trajectory metrics: alignment, ATE, RPE and KITTI drift on trajectories with known
// errors; degenerate inputs; no allocation.
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <Eigen/Dense>

#include "firmware_like/report/trajectory_metrics.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Traj {
  std::vector<std::int64_t> t_ns;
  std::vector<SE3> est, gt;
  std::vector<double> scratch;
  TrajectorySpan span() {
    scratch.assign(MetricsScratchSize(gt.size()), 0.0);
    TrajectorySpan s;
    s.t_ns = t_ns.data();
    s.est = est.data();
    s.gt = gt.data();
    s.n = gt.size();
    return s;
  }
};

// A smooth 3-D ground truth at `rate_hz`, moving at about `speed` m/s along a gentle
// curve, the camera looking along the motion with some roll/pitch wobble.
Traj MakeCurve(std::size_t n, double rate_hz = 20.0, double speed = 1.0, double curvature = 1.0) {
  Traj t;
  for (std::size_t i = 0; i < n; ++i) {
    const double time = static_cast<double>(i) / rate_hz;
    const double s = speed * time;
    const Vec3 p(s, curvature * 5.0 * std::sin(s / 20.0), curvature * 0.5 * std::sin(s / 7.0));
    const double yaw = std::atan(curvature * 0.25 * std::cos(s / 20.0));
    const SO3 R = SO3::Exp(Vec3(0.0, 0.0, yaw)) * SO3::Exp(Vec3(0.05 * std::sin(s), 0.03 * std::cos(0.7 * s), 0.0));
    t.t_ns.push_back(1403715273262142976LL + static_cast<std::int64_t>(std::llround(time * 1e9)));
    t.gt.push_back(SE3(R, p));
  }
  t.est = t.gt;
  return t;
}

TrajectoryMetrics Metrics(Traj& t, const MetricsConfig& cfg = MetricsConfig{}) {
  TrajectoryMetrics m;
  const TrajectorySpan s = t.span();
  REQUIRE_OK(ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m));
  return m;
}

void RequireAllFinite(const TrajectoryMetrics& m) {
  CHECK(std::isfinite(m.path_length_m));
  CHECK(std::isfinite(m.ate.rmse_m));
  CHECK(std::isfinite(m.ate.max_m));
  CHECK(std::isfinite(m.ate.unaligned_rmse_m));
  CHECK(std::isfinite(m.rpe.trans_rmse_m));
  CHECK(std::isfinite(m.rpe.trans_pct));
  CHECK(std::isfinite(m.rpe.rot_rmse_deg));
  CHECK(std::isfinite(m.rpe.rot_deg_per_unit));
  CHECK(std::isfinite(m.drift.trans_pct));
  CHECK(std::isfinite(m.drift.rot_deg_per_m));
  CHECK(m.alignment.T_gt_est.translation().allFinite());
  CHECK(m.alignment.T_gt_est.rotation().quaternion().coeffs().allFinite());
}

// The devkit's calcSequenceErrors written independently with 4x4 matrices and its own
// order pose_error = inv(delta_result) * delta_gt and linear segment search.
double DevkitDriftPct(const std::vector<SE3>& gt, const std::vector<SE3>& est,
                      const std::vector<double>& lengths, std::size_t step) {
  std::vector<double> dist(gt.size(), 0.0);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    const Mat4 a = gt[i - 1].Matrix(), b = gt[i].Matrix();
    const double dx = a(0, 3) - b(0, 3), dy = a(1, 3) - b(1, 3), dz = a(2, 3) - b(2, 3);
    dist[i] = dist[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  double sum = 0.0;
  std::size_t num = 0;
  for (std::size_t first = 0; first < gt.size(); first += step) {
    for (double len : lengths) {
      long last = -1;
      for (std::size_t i = first; i < dist.size(); ++i) {
        if (dist[i] > dist[first] + len) {
          last = static_cast<long>(i);
          break;
        }
      }
      if (last == -1) continue;
      const auto l = static_cast<std::size_t>(last);
      const Mat4 delta_gt = gt[first].Matrix().inverse() * gt[l].Matrix();
      const Mat4 delta_result = est[first].Matrix().inverse() * est[l].Matrix();
      const Mat4 pose_error = delta_result.inverse() * delta_gt;
      const double t_err = pose_error.block<3, 1>(0, 3).norm();
      sum += t_err / len;
      ++num;
    }
  }
  return num == 0 ? 0.0 : 100.0 * sum / static_cast<double>(num);
}

}  // namespace

TEST_CASE("metrics: identical trajectories give zero everywhere") {
  Traj t = MakeCurve(600);
  const TrajectoryMetrics m = Metrics(t);
  RequireAllFinite(m);
  CHECK(m.poses == 600);
  CHECK(m.alignment.rank == 3);
  CHECK(m.path_length_m == Approx(30.0).epsilon(0.05));
  CHECK(m.ate.rmse_m == Approx(0.0).margin(1e-9));
  CHECK(m.ate.unaligned_rmse_m == 0.0);
  CHECK(m.rpe.pairs > 500);
  CHECK(m.rpe.trans_rmse_m == Approx(0.0).margin(1e-9));
  CHECK(m.rpe.rot_rmse_deg == Approx(0.0).margin(1e-6));
  CHECK(m.drift.segments > 1000);
  CHECK(m.drift.trans_pct == Approx(0.0).margin(1e-9));
}

TEST_CASE("metrics: a rigid transform of the whole estimate is removed by the alignment") {
  Traj t = MakeCurve(400);
  const SE3 T = SE3::Exp((Vec6() << 3.0, -2.0, 0.5, 0.3, -0.2, 1.1).finished());
  for (auto& p : t.est) p = T * p;
  const TrajectoryMetrics m = Metrics(t);
  RequireAllFinite(m);
  CHECK(m.ate.unaligned_rmse_m > 1.0);
  CHECK(m.ate.rmse_m == Approx(0.0).margin(1e-9));
  // The alignment found is the inverse of what was applied.
  const Vec6 residual = (m.alignment.T_gt_est * T).Log();
  CHECK(residual.norm() == Approx(0.0).margin(1e-9));
  // Relative metrics never see a global transform.
  CHECK(m.rpe.trans_rmse_m == Approx(0.0).margin(1e-9));
  CHECK(m.drift.trans_pct == Approx(0.0).margin(1e-7));
  CHECK(m.drift.rot_deg_per_m == Approx(0.0).margin(1e-5));
}

TEST_CASE("metrics: constant scale drift of k percent reads as k percent") {
  for (double k : {0.01, 0.05}) {
    // A straight path: chord = path length, so the relative translation error of every
    // segment is exactly k times the travelled distance.
    Traj t = MakeCurve(2000, 20.0, 1.0, 0.0);
    for (std::size_t i = 0; i < t.est.size(); ++i) {
      t.est[i] = SE3(t.gt[i].rotation(), (1.0 + k) * t.gt[i].translation());
    }
    MetricsConfig cfg;
    cfg.rpe.kind = SegmentKind::kDistance;
    cfg.rpe.delta_m = 10.0;
    const TrajectoryMetrics m = Metrics(t, cfg);
    RequireAllFinite(m);
    INFO("k = " << k << " drift " << m.drift.trans_pct << " rpe " << m.rpe.trans_pct);
    // The devkit ends a segment at the first frame beyond `len`: overshoot < 0.05 m / len.
    CHECK(m.drift.trans_pct == Approx(100.0 * k).epsilon(0.01));
    CHECK(m.rpe.trans_pct == Approx(100.0 * k).epsilon(0.01));
    CHECK(m.rpe.trans_rmse_m == Approx(k * 10.0).epsilon(0.01));
    CHECK(m.drift.rot_deg_per_m == Approx(0.0).margin(1e-5));
    for (std::size_t l = 0; l < m.drift.n_lengths; ++l) {
      CHECK(m.drift.length_m[l] == Approx(0.1 * static_cast<double>(l + 1) * m.path_length_m));
      CHECK(m.drift.length_trans_pct[l] == Approx(100.0 * k).epsilon(0.01));
    }
  }
}

TEST_CASE("metrics: drift equals an independent devkit-order implementation") {
  Traj t = MakeCurve(900);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  // A random-walk estimate (odometry-like error growth).
  SE3 drift;
  for (std::size_t i = 0; i < t.est.size(); ++i) {
    drift = drift * SE3::Exp((Vec6() << 0.002 * noise(rng), 0.002 * noise(rng), 0.002 * noise(rng),
                              0.0005 * noise(rng), 0.0005 * noise(rng), 0.0005 * noise(rng))
                                 .finished());
    t.est[i] = drift * t.gt[i];
  }
  for (std::size_t step : {std::size_t{1}, std::size_t{10}}) {
    MetricsConfig cfg;
    cfg.drift.step = step;
    const TrajectoryMetrics m = Metrics(t, cfg);
    std::vector<double> lengths;
    for (std::size_t l = 0; l < m.drift.n_lengths; ++l) lengths.push_back(m.drift.length_m[l]);
    const double expected = DevkitDriftPct(t.gt, t.est, lengths, step);
    CHECK(expected > 0.1);
    CHECK(m.drift.trans_pct == Approx(expected).epsilon(1e-9));
  }
  // Absolute lengths (KITTI's own 100..800 m need a longer path: none fit here).
  DriftConfig kitti = DriftConfig::Kitti();
  CHECK(kitti.n_lengths == 8);
  CHECK(kitti.lengths[7] == 800.0);
  MetricsConfig cfg;
  cfg.drift = kitti;
  const TrajectoryMetrics m = Metrics(t, cfg);
  CHECK(m.drift.segments == 0);
  CHECK(m.drift.trans_pct == 0.0);
  cfg.drift.lengths_are_fractions = false;
  cfg.drift.n_lengths = 2;
  cfg.drift.lengths[0] = 5.0;
  cfg.drift.lengths[1] = 20.0;
  const TrajectoryMetrics m2 = Metrics(t, cfg);
  CHECK(m2.drift.segments > 0);
  CHECK(m2.drift.trans_pct == Approx(DevkitDriftPct(t.gt, t.est, {5.0, 20.0}, 10)).epsilon(1e-9));
}

TEST_CASE("metrics: the KITTI benchmark errors appear once the path exceeds 100 m") {
  // 20 Hz at 1 m/s: 95 m give no 100 m segment, 125 m do; a straight line with 1 % scale error.
  for (std::size_t n : {std::size_t{1900}, std::size_t{2500}}) {
    Traj t = MakeCurve(n, 20.0, 1.0, 0.0);
    for (std::size_t i = 0; i < t.est.size(); ++i) t.est[i] = SE3(t.gt[i].rotation(), 1.01 * t.gt[i].translation());
    const TrajectoryMetrics m = Metrics(t);
    INFO(n << " poses, path " << m.path_length_m << " m: " << m.kitti.segments << " segments, " << m.kitti.trans_pct
           << " %");
    if (n == 1900) {
      CHECK(m.kitti.segments == 0);
      continue;
    }
    CHECK(m.kitti.segments > 0);
    CHECK(m.kitti.trans_pct == Approx(1.0).epsilon(0.01));
    CHECK(m.kitti.trans_pct == Approx(DevkitDriftPct(t.gt, t.est, {100, 200, 300, 400, 500, 600, 700, 800}, 10))
                                   .epsilon(1e-9));
    CHECK(m.kitti.rot_deg_per_m == Approx(0.0).margin(1e-6));
  }
}

TEST_CASE("metrics: position noise of known sigma gives ATE of sqrt(3) sigma") {
  const double sigma = 0.05;  // per axis [m]
  Traj t = MakeCurve(4000);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, sigma);
  for (auto& p : t.est) p = SE3(p.rotation(), p.translation() + Vec3(noise(rng), noise(rng), noise(rng)));
  const TrajectoryMetrics m = Metrics(t);
  RequireAllFinite(m);
  INFO("ATE " << m.ate.rmse_m);
  CHECK(m.ate.rmse_m == Approx(std::sqrt(3.0) * sigma).epsilon(0.03));
  CHECK(m.ate.unaligned_rmse_m >= m.ate.rmse_m);
  // RPE of two independent noisy positions: sqrt(2) * sqrt(3) sigma.
  CHECK(m.rpe.trans_rmse_m == Approx(std::sqrt(6.0) * sigma).epsilon(0.05));
}

TEST_CASE("metrics: a constant rotation rate error reads in deg/s and deg/m") {
  // Straight line at 1 m/s with identity orientation; the estimate yaws at b deg/s.
  const double b_deg = 2.0;
  Traj t = MakeCurve(1000, 20.0, 1.0, 0.0);
  for (std::size_t i = 0; i < t.gt.size(); ++i) {
    t.gt[i] = SE3(SO3(), t.gt[i].translation());
    const double time = static_cast<double>(i) / 20.0;
    t.est[i] = SE3(SO3::Exp(Vec3(0.0, 0.0, b_deg * kPi / 180.0 * time)), t.gt[i].translation());
  }
  MetricsConfig cfg;
  const TrajectoryMetrics by_time = Metrics(t, cfg);
  CHECK(by_time.rpe.kind == SegmentKind::kTime);
  CHECK(by_time.rpe.delta == 1.0);
  CHECK(by_time.rpe.rot_deg_per_unit == Approx(b_deg).epsilon(1e-6));
  CHECK(by_time.rpe.rot_rmse_deg == Approx(b_deg).epsilon(1e-6));
  cfg.rpe.kind = SegmentKind::kDistance;
  cfg.rpe.delta_m = 5.0;
  const TrajectoryMetrics by_dist = Metrics(t, cfg);
  CHECK(by_dist.rpe.rot_deg_per_unit == Approx(b_deg).epsilon(0.02));
  CHECK(by_dist.rpe.rot_rmse_deg == Approx(5.0 * b_deg).epsilon(0.02));
  CHECK(by_dist.drift.rot_deg_per_m == Approx(b_deg).epsilon(0.02));
}

TEST_CASE("metrics: gaps longer than the overshoot limit are skipped") {
  Traj t = MakeCurve(200);
  for (std::size_t i = 100; i < t.t_ns.size(); ++i) t.t_ns[i] += 5000000000LL;  // a 5 s gap
  const TrajectoryMetrics m = Metrics(t);
  CHECK(m.rpe.skipped > 0);
  CHECK(m.rpe.pairs + m.rpe.skipped <= 200);
}

TEST_CASE("metrics: degenerate inputs give an error or a defined value, never NaN") {
  std::vector<double> scratch(8);
  TrajectoryMetrics m;
  MetricsConfig cfg;

  SECTION("no poses") {
    TrajectorySpan s;
    CHECK(ComputeTrajectoryMetrics(s, cfg, scratch.data(), scratch.size(), &m).code() ==
          StatusCode::kInvalidArgument);
    Alignment a;
    CHECK(AlignSE3(s, &a).code() == StatusCode::kInvalidArgument);
  }
  SECTION("one pose") {
    Traj t = MakeCurve(1);
    t.est[0] = SE3(SO3::Exp(Vec3(0.1, 0.2, 0.3)), Vec3(5, 6, 7));
    m = Metrics(t);
    RequireAllFinite(m);
    CHECK(m.alignment.rank == 0);
    CHECK(m.alignment.degenerate());
    CHECK(m.ate.rmse_m == Approx(0.0).margin(1e-12));
    CHECK(m.ate.unaligned_rmse_m > 1.0);
    CHECK(m.path_length_m == 0.0);
    CHECK(m.rpe.pairs == 0);
    CHECK(m.rpe.trans_rmse_m == 0.0);
    CHECK(m.drift.segments == 0);
  }
  SECTION("two poses") {
    Traj t = MakeCurve(2);
    const SE3 T = SE3::Exp((Vec6() << 1, 2, 3, 0.4, 0.5, 0.6).finished());
    for (auto& p : t.est) p = T * p;
    m = Metrics(t);
    RequireAllFinite(m);
    CHECK(m.alignment.rank == 1);
    CHECK(m.ate.rmse_m == Approx(0.0).margin(1e-9));
    CHECK(m.rpe.pairs == 0);  // 0.05 s apart, the segment is 1 s
  }
  SECTION("colinear positions") {
    Traj t = MakeCurve(300, 20.0, 1.0, 0.0);
    for (auto& p : t.gt) p = SE3(p.rotation(), Vec3(p.translation().x(), 0.0, 0.0));
    const SE3 T = SE3::Exp((Vec6() << 1, 2, 3, 0.4, 0.5, 0.6).finished());
    for (std::size_t i = 0; i < t.gt.size(); ++i) t.est[i] = T * t.gt[i];
    m = Metrics(t);
    RequireAllFinite(m);
    CHECK(m.alignment.rank == 1);
    CHECK(m.ate.rmse_m == Approx(0.0).margin(1e-9));
    CHECK(m.drift.trans_pct == Approx(0.0).margin(1e-7));
  }
  SECTION("no motion at all") {
    Traj t = MakeCurve(100);
    for (auto& p : t.gt) p = SE3(p.rotation(), Vec3(1, 2, 3));
    t.est = t.gt;
    m = Metrics(t);
    RequireAllFinite(m);
    CHECK(m.path_length_m == 0.0);
    CHECK(m.drift.segments == 0);
    CHECK(m.rpe.pairs > 0);
    CHECK(m.rpe.pct_pairs == 0);
    CHECK(m.rpe.trans_pct == 0.0);
  }
  SECTION("a NaN pose is an error naming the index") {
    Traj t = MakeCurve(50);
    t.est[17] = SE3(SO3(), Vec3(0.0, std::nan(""), 0.0));
    const TrajectorySpan s = t.span();
    const Status st = ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m);
    CHECK(st.code() == StatusCode::kInvalidArgument);
    CHECK(st.index() == 17);
    CHECK(std::string(st.key()) == "estimate");
    t.est[17] = t.gt[17];
    Quat q;
    q.coeffs() << 0.0, HUGE_VAL, 0.0, 1.0;
    t.gt[3] = SE3(SO3::FromQuaternion(q), Vec3::Zero());
    const Status st2 = ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m);
    CHECK(st2.code() == StatusCode::kInvalidArgument);
    CHECK(std::string(st2.key()) == "ground_truth");
  }
  SECTION("decreasing timestamps, missing timestamps, small scratch, bad config") {
    Traj t = MakeCurve(50);
    t.t_ns[20] = t.t_ns[19] - 1;
    TrajectorySpan s = t.span();
    CHECK(ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m).code() ==
          StatusCode::kInvalidArgument);
    s.t_ns = nullptr;  // time segments need timestamps, distance segments do not
    CHECK(ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m).code() ==
          StatusCode::kInvalidArgument);
    MetricsConfig dist_cfg;
    dist_cfg.rpe.kind = SegmentKind::kDistance;
    dist_cfg.rpe.delta_m = 0.5;
    REQUIRE_OK(ComputeTrajectoryMetrics(s, dist_cfg, t.scratch.data(), t.scratch.size(), &m));
    CHECK(m.rpe.pairs > 0);
    CHECK(ComputeTrajectoryMetrics(s, dist_cfg, t.scratch.data(), 10, &m).code() ==
          StatusCode::kInvalidArgument);
    dist_cfg.drift.n_lengths = 0;
    CHECK(ComputeTrajectoryMetrics(s, dist_cfg, t.scratch.data(), t.scratch.size(), &m).code() ==
          StatusCode::kInvalidArgument);
    dist_cfg = MetricsConfig{};
    dist_cfg.rpe.delta_s = std::nan("");
    s.t_ns = t.t_ns.data();
    t.t_ns[20] = t.t_ns[19];
    CHECK(ComputeTrajectoryMetrics(s, dist_cfg, t.scratch.data(), t.scratch.size(), &m).code() ==
          StatusCode::kInvalidArgument);
  }
}

TEST_CASE("metrics: the computation does not allocate") {
  Traj t = MakeCurve(1500);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (auto& p : t.est) p = SE3(p.rotation(), p.translation() + Vec3(noise(rng), noise(rng), noise(rng)));
  const TrajectorySpan s = t.span();
  MetricsConfig cfg;
  TrajectoryMetrics m;
  Status st;
  REQUIRE(alloc_guard::Installed());
  {
    alloc_guard::NoAllocScope scope;
    st = ComputeTrajectoryMetrics(s, cfg, t.scratch.data(), t.scratch.size(), &m);
    cfg.rpe.kind = SegmentKind::kDistance;
    if (st.ok()) st = ComputeRpe(s, cfg.rpe, t.scratch.data(), t.scratch.size(), &m.rpe);
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  REQUIRE_OK(st);
  CHECK(m.ate.rmse_m > 0.0);
}
