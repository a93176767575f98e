// The metrics on 3x4 pose matrices and frame-associated poses: alignment modes, frame maps
// with missing frames (checked against an independent implementation of kitti-odom-eval's
// loops on 4x4 matrices and frame-keyed maps), frame RPE, the odometry pipeline; no
// allocation.
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "firmware_like/report/odometry_eval.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::report;

namespace {

// A 3-D drive over `n` frames, 1 m per frame along a curve, with some pitch and roll.
std::vector<Mat34> Drive(std::size_t n, double curvature = 1.0) {
  std::vector<Mat34> poses;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i);
    const Vec3 p(20.0 * std::sin(curvature * s / 40.0), 0.3 * std::sin(s / 9.0), s);
    const SO3 R = SO3::Exp(Vec3(0.0, curvature * s / 40.0, 0.0)) * SO3::Exp(Vec3(0.02 * std::sin(s / 5.0), 0.0, 0.01));
    poses.push_back(ToMat34(SE3(R, p)));
  }
  return poses;
}

// A per-frame error: a slow rotation drift and 1 % too long steps.
std::vector<Mat34> Perturb(const std::vector<Mat34>& gt) {
  std::vector<Mat34> est;
  Mat34 acc = gt.front();
  est.push_back(acc);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    Mat34 step = Between(gt[i - 1], gt[i]);
    step.col(3) *= 1.01;
    step.leftCols<3>() = step.leftCols<3>() * SO3::Exp(Vec3(0.0, 2e-4, 1e-4)).Matrix();
    acc = Compose(acc, step);
    est.push_back(acc);
  }
  return est;
}

Mat4 To4(const Mat34& m) {
  Mat4 r = Mat4::Identity();
  r.topRows<3>() = m;
  return r;
}

// kitti-odom-eval's calc_sequence_errors and compute_RPE, written independently: poses in
// maps keyed by frame, 4x4 matrices, linear search, map membership for missing frames.
double ToolAngle(const Mat4& e) { return std::acos(std::max(-1.0, std::min(1.0, 0.5 * (e.trace() - 2.0)))); }

struct ToolSegments {
  double t_err = 0.0, r_err = 0.0;  // means of t/len and angle/len
  std::size_t segments = 0;
};
ToolSegments ToolSubsequences(const std::map<std::size_t, Mat4>& gt, const std::map<std::size_t, Mat4>& est) {
  std::vector<double> dist{0.0};
  for (auto it = std::next(gt.begin()); it != gt.end(); ++it) {
    dist.push_back(dist.back() + (it->second.block<3, 1>(0, 3) - std::prev(it)->second.block<3, 1>(0, 3)).norm());
  }
  ToolSegments f;
  for (std::size_t first = 0; first < gt.size(); first += 10) {
    for (int l = 1; l <= 8; ++l) {
      const double len = 100.0 * l;
      std::size_t last = 0;
      bool found = false;
      for (std::size_t i = first; i < dist.size() && !found; ++i) {
        if (dist[i] > dist[first] + len) last = i, found = true;
      }
      if (!found || est.count(first) == 0 || est.count(last) == 0) continue;
      const Mat4 dg = gt.at(first).inverse() * gt.at(last);
      const Mat4 de = est.at(first).inverse() * est.at(last);
      const Mat4 e = de.inverse() * dg;
      f.t_err += e.block<3, 1>(0, 3).norm() / len;
      f.r_err += ToolAngle(e) / len;
      ++f.segments;
    }
  }
  f.t_err /= static_cast<double>(f.segments);
  f.r_err /= static_cast<double>(f.segments);
  return f;
}

// Means of |trans(E)| and angle(E) from each estimated frame to the next (every one there).
std::pair<double, double> ToolRpe(const std::map<std::size_t, Mat4>& gt, const std::map<std::size_t, Mat4>& est) {
  double t = 0.0, r = 0.0;
  std::size_t pairs = 0;
  for (auto it = est.begin(); std::next(it) != est.end(); ++it) {
    const std::size_t i = it->first;
    const Mat4 e = (gt.at(i).inverse() * gt.at(i + 1)).inverse() * (est.at(i).inverse() * est.at(i + 1));
    t += e.block<3, 1>(0, 3).norm();
    r += ToolAngle(e);
    ++pairs;
  }
  return {t / static_cast<double>(pairs), r / static_cast<double>(pairs)};
}

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

}  // namespace

TEST_CASE("pose matrices: the affine inverse of a rounded rotation, the two angles") {
  Mat34 a = ToMat34(SE3(SO3::Exp(Vec3(0.3, -0.2, 0.9)), Vec3(4.0, -2.0, 7.0)));
  a(0, 1) += 3e-7;  // a KITTI file's rounding: no longer a rotation
  a(2, 2) -= 2e-7;
  const Mat34 id = Compose(InverseAffine(a), a);
  CHECK((id - IdentityMat34()).norm() < 1e-14);
  CHECK((Between(a, a) - IdentityMat34()).norm() < 1e-14);
  const double theta = 1e-3;
  const Mat34 small = ToMat34(SE3(SO3::Exp(Vec3(0.0, theta, 0.0)), Vec3::Zero()));
  CHECK(RotationAngle(small) == Approx(theta).epsilon(1e-12));
  CHECK(TraceAngle(small) == Approx(theta).epsilon(1e-7));
  CHECK(RotationAngle(ToMat34(SE3(SO3::Exp(Vec3(3.0, 0.0, 0.0)), Vec3::Zero()))) == Approx(3.0).epsilon(1e-12));
  const std::vector<SE3> se3{SE3(SO3::Exp(Vec3(0.1, 0.2, 0.3)), Vec3(1, 2, 3))};
  const PoseArray view(se3.data(), se3.size());
  CHECK((view[0] - ToMat34(se3[0])).norm() == 0.0);
  CHECK(view.Position(0) == Vec3(1, 2, 3));
}

TEST_CASE("alignment: each mode removes what it may change and nothing else") {
  const std::vector<Mat34> gt = Drive(300);
  const SE3 T = SE3::Exp((Vec6() << 5.0, -3.0, 2.0, 0.2, -0.4, 0.7).finished());
  const double s = 0.8;
  std::vector<Mat34> est(gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {  // est = T * [R, s p]: a similarity of gt
    Mat34 m = gt[i];
    m.col(3) *= s;
    est[i] = Compose(ToMat34(T), m);
  }
  AssociatedPoses p;
  p.gt = PoseArray(gt.data(), gt.size());
  p.est = PoseArray(est.data(), est.size());
  Alignment a;
  AteResult ate;
  REQUIRE_OK(Align(p, AlignMode::kSim3, &a));
  CHECK(a.scale == Approx(1.0 / s).epsilon(1e-12));
  REQUIRE_OK(ComputeAte(p, a, &ate));
  CHECK(ate.rmse_m < 1e-9);
  CHECK(ate.unaligned_rmse_m > 1.0);
  REQUIRE_OK(Align(p, AlignMode::kSE3, &a));
  CHECK(a.scale == 1.0);
  REQUIRE_OK(ComputeAte(p, a, &ate));
  CHECK(ate.rmse_m > 1.0);  // a rigid transform cannot undo the 20 % scale
  REQUIRE_OK(Align(p, AlignMode::kNone, &a));
  CHECK(a.scale == 1.0);
  CHECK(a.T_gt_est.translation().norm() == 0.0);
  CHECK(!a.degenerate());

  // Scale only: a shrunken copy (same frame) is restored exactly; with a rotation as well
  // the least-squares scale is the projection sum(x.y) / sum(x.x).
  for (std::size_t i = 0; i < gt.size(); ++i) est[i].col(3) = s * gt[i].col(3);
  REQUIRE_OK(Align(p, AlignMode::kScale, &a));
  CHECK(a.scale == Approx(1.0 / s).epsilon(1e-12));
  CHECK(a.rank == 1);
  REQUIRE_OK(ComputeAte(p, a, &ate));
  CHECK(ate.rmse_m < 1e-9);
  const Mat34 aligned = ApplyAlignment(a, est[10]);
  CHECK((aligned.col(3) - gt[10].col(3)).norm() < 1e-9);
  CHECK((aligned.leftCols<3>() - est[10].leftCols<3>()).norm() == 0.0);
}

TEST_CASE("frame-associated poses: missing frames are left out as kitti-odom-eval leaves them out") {
  const std::vector<Mat34> gt = Drive(1500);
  const std::vector<Mat34> full = Perturb(gt);
  // The estimate lacks frames 0..3, 700..749 and the last 5.
  std::vector<Mat34> est;
  std::vector<std::size_t> frame;
  std::map<std::size_t, Mat4> gt_map, est_map;
  for (std::size_t f = 0; f < gt.size(); ++f) {
    gt_map[f] = To4(gt[f]);
    if (f < 4 || (f >= 700 && f < 750) || f >= gt.size() - 5) continue;
    est.push_back(full[f]);
    frame.push_back(f);
    est_map[f] = To4(full[f]);
  }
  AssociatedPoses p;
  p.gt = PoseArray(gt.data(), gt.size());
  p.est = PoseArray(est.data(), est.size());
  p.frame = frame.data();
  REQUIRE_OK(ValidateAssociated(p));
  CHECK(p.EstimateAt(3) == AssociatedPoses::kNoPose);
  CHECK(p.EstimateAt(4) == 0);
  CHECK(p.EstimateAt(750) == 696);
  std::vector<double> scratch(MetricsScratchSize(gt.size()));
  DriftResult d;
  REQUIRE_OK(ComputeKittiDrift(p, DriftConfig::Kitti(), scratch.data(), scratch.size(), &d));
  CHECK(d.unmatched > 0);

  // The tool's loops. Its RPE pairs frame i with frame i + 1 and stops at a missing one,
  // so for the pairs it runs on each stretch of consecutive frames; its sub-sequence
  // errors see the gaps themselves.
  const ToolSegments tool = ToolSubsequences(gt_map, est_map);
  CHECK(d.segments == tool.segments);
  CHECK(d.trans_pct == Approx(100.0 * tool.t_err).epsilon(1e-12));
  CHECK(d.rot_deg_per_m == Approx(kRadToDeg * tool.r_err).epsilon(1e-9));

  RpeConfig rc;
  rc.kind = SegmentKind::kFrames;
  RpeResult r;
  REQUIRE_OK(ComputeRpe(p, rc, scratch.data(), scratch.size(), &r));
  CHECK(r.pairs == est.size() - 2);  // 699 -> 700 and 1494 -> 1495 end at frames without a pose
  CHECK(r.skipped == 2);
  std::map<std::size_t, Mat4> before(est_map.begin(), est_map.find(750));
  std::map<std::size_t, Mat4> after(est_map.find(750), est_map.end());
  const auto a = ToolRpe(gt_map, before), b = ToolRpe(gt_map, after);
  const double na = static_cast<double>(before.size() - 1), nb = static_cast<double>(after.size() - 1);
  CHECK(r.trans_mean_m == Approx((na * a.first + nb * b.first) / (na + nb)).epsilon(1e-12));
  CHECK(r.rot_mean_deg == Approx(kRadToDeg * (na * a.second + nb * b.second) / (na + nb)).epsilon(1e-9));

  // The same poses as SE3 (exact rotations) give the same figures.
  std::vector<SE3> gt_se3, est_se3;
  for (const Mat34& m : gt) gt_se3.push_back(SE3(SO3::FromMatrix(m.leftCols<3>()), m.col(3)));
  for (const Mat34& m : est) est_se3.push_back(SE3(SO3::FromMatrix(m.leftCols<3>()), m.col(3)));
  AssociatedPoses q = p;
  q.gt = PoseArray(gt_se3.data(), gt_se3.size());
  q.est = PoseArray(est_se3.data(), est_se3.size());
  DriftResult d2;
  REQUIRE_OK(ComputeKittiDrift(q, DriftConfig::Kitti(), scratch.data(), scratch.size(), &d2));
  CHECK(d2.segments == d.segments);
  CHECK(d2.trans_pct == Approx(d.trans_pct).epsilon(1e-9));
}

TEST_CASE("frame-associated poses: bad frame maps are errors naming the index") {
  const std::vector<Mat34> gt = Drive(20), est = Drive(20);
  std::vector<std::size_t> frame{0, 1, 2, 2, 4};
  AssociatedPoses p;
  p.gt = PoseArray(gt.data(), gt.size());
  p.est = PoseArray(est.data(), frame.size());
  p.frame = frame.data();
  Status st = ValidateAssociated(p);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(st.key()) == "frame");
  CHECK(st.index() == 3);
  frame = {0, 1, 2, 3, 20};
  st = ValidateAssociated(p);
  CHECK(st.index() == 4);
  p.frame = nullptr;
  p.gt = PoseArray(gt.data(), 4);
  st = ValidateAssociated(p);  // five estimated poses, four frames
  CHECK(st.code() == StatusCode::kInvalidArgument);
  p.est = PoseArray();
  CHECK(ValidateAssociated(p).code() == StatusCode::kInvalidArgument);
  RpeConfig rc;
  rc.kind = SegmentKind::kFrames;
  rc.delta_frames = 0;
  std::vector<double> scratch(20);
  RpeResult r;
  p.est = PoseArray(est.data(), 4);
  CHECK(std::string(ComputeRpe(p, rc, scratch.data(), scratch.size(), &r).key()) == "rpe.delta_frames");
}

TEST_CASE("odometry evaluation: relative to the first pose, aligned, without allocating") {
  std::vector<Mat34> gt = Drive(900);
  std::vector<Mat34> est = Perturb(gt);
  // Each file in a world of its own: the figures do not depend on it.
  const Mat34 wg = ToMat34(SE3::Exp((Vec6() << 100, 20, -5, 0.1, 0.2, -0.3).finished()));
  const Mat34 we = ToMat34(SE3::Exp((Vec6() << -7, 3, 1, -0.5, 0.4, 1.0).finished()));
  std::vector<Mat34> gt_w(gt.size()), est_w(est.size());
  for (std::size_t i = 0; i < gt.size(); ++i) gt_w[i] = Compose(wg, gt[i]);
  for (std::size_t i = 0; i < est.size(); ++i) est_w[i] = Compose(we, est[i]);
  std::vector<Mat34> gt_work(gt.size()), est_work(est.size());
  std::vector<double> scratch(MetricsScratchSize(gt.size()));
  auto run = [&](const std::vector<Mat34>& g, const std::vector<Mat34>& e, AlignMode mode) {
    AssociatedPoses p;
    p.gt = PoseArray(g.data(), g.size());
    p.est = PoseArray(e.data(), e.size());
    OdometryConfig cfg;
    cfg.align = mode;
    OdometryMetrics m;
    REQUIRE_OK(EvaluateOdometry(p, cfg, gt_work.data(), gt_work.size(), est_work.data(), est_work.size(),
                                scratch.data(), scratch.size(), &m));
    return m;
  };
  const OdometryMetrics a = run(gt, est, AlignMode::kNone);
  const OdometryMetrics b = run(gt_w, est_w, AlignMode::kNone);
  CHECK(b.t_err_pct == Approx(a.t_err_pct).epsilon(1e-9));
  CHECK(b.ate.rmse_m == Approx(a.ate.rmse_m).epsilon(1e-9));
  CHECK(b.end_error_m == Approx(a.end_error_m).epsilon(1e-9));
  CHECK(a.t_err_pct > 0.9);  // 1 % too long steps and a rotation drift
  CHECK(a.subsequences.segments > 0);
  CHECK(a.path_length_m == Approx(PathLength(PoseArray(gt.data(), gt.size()))).epsilon(1e-12));
  CHECK(a.end_error_pct == Approx(100.0 * a.end_error_m / a.path_length_m).epsilon(1e-12));
  // The relative estimate starts at the identity.
  CHECK((est_work[0] - IdentityMat34()).norm() < 1e-14);
  const OdometryMetrics s = run(gt_w, est_w, AlignMode::kSim3);
  CHECK(s.alignment.scale < 1.0);
  CHECK(s.ate.rmse_m < a.ate.rmse_m);
  CHECK(s.rpe.rot_mean_deg == Approx(a.rpe.rot_mean_deg).epsilon(1e-6));  // rotations are not scaled
  CHECK(s.rpe.trans_mean_m < a.rpe.trans_mean_m);

  AssociatedPoses p;
  p.gt = PoseArray(gt_w.data(), gt_w.size());
  p.est = PoseArray(est_w.data(), est_w.size());
  OdometryConfig cfg;
  cfg.align = AlignMode::kSim3;
  OdometryMetrics m;
  Status st;
  REQUIRE(alloc_guard::Installed());
  {
    alloc_guard::NoAllocScope scope;
    st = EvaluateOdometry(p, cfg, gt_work.data(), gt_work.size(), est_work.data(), est_work.size(), scratch.data(),
                          scratch.size(), &m);
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  REQUIRE_OK(st);
  CHECK(EvaluateOdometry(p, cfg, gt_work.data(), 10, est_work.data(), est_work.size(), scratch.data(),
                         scratch.size(), &m)
            .code() == StatusCode::kInvalidArgument);
}
