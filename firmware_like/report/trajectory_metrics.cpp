#include "firmware_like/report/trajectory_metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>

namespace swba::report {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

int IndexOf(std::size_t i) noexcept {
  return i > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(i);
}

bool FinitePose(const SE3& T) noexcept {
  return T.translation().allFinite() && T.rotation().quaternion().coeffs().allFinite();
}

// dist[f] = ground-truth path length from frame 0 to frame f (the devkit's
// trajectoryDistances: summed in the same order, so the segment ends agree).
void CumulativeDistances(const PoseArray& gt, double* dist) noexcept {
  dist[0] = 0.0;
  Vec3 prev = gt.Position(0);
  for (std::size_t i = 1; i < gt.size(); ++i) {
    const Vec3 p = gt.Position(i);
    dist[i] = dist[i - 1] + (p - prev).norm();
    prev = p;
  }
}

Status CheckScratch(std::size_t n, const double* scratch, std::size_t scratch_size) noexcept {
  if (scratch == nullptr || scratch_size < MetricsScratchSize(n)) {
    return Status(StatusCode::kInvalidArgument, "scratch smaller than MetricsScratchSize(n)",
                  "scratch");
  }
  return Status::Ok();
}

double SafeSqrtMean(double sum, std::size_t n) noexcept {
  return n == 0 ? 0.0 : std::sqrt(std::max(0.0, sum) / static_cast<double>(n));
}
double SafeMean(double sum, std::size_t n) noexcept {
  return n == 0 ? 0.0 : sum / static_cast<double>(n);
}

// The relative motions of ground truth and estimate between estimated poses a and b.
struct RelativeMotion {
  Mat34 gt, est;
};
RelativeMotion Relative(const AssociatedPoses& p, std::size_t a, std::size_t b) noexcept {
  return {Between(p.gt[p.Frame(a)], p.gt[p.Frame(b)]), Between(p.est[a], p.est[b])};
}

// Umeyama, "Least-squares estimation of transformation parameters between two point
// patterns", PAMI 1991, eqs. 34-42:
//   mu_e, mu_g the centroids, Sigma = 1/n sum (p_g - mu_g)(p_e - mu_e)^T = U D V^T,
//   S = diag(1, 1, det(U) det(V)),  R = U S V^T,
//   c = trace(D S) / sigma_e^2 with sigma_e^2 = 1/n sum |p_e - mu_e|^2 (with scale; else 1),
//   t = mu_g - c R mu_e.
void Umeyama(const AssociatedPoses& p, bool with_scale, Alignment* out) noexcept {
  const std::size_t n = p.est.size();
  const double inv_n = 1.0 / static_cast<double>(n);
  Vec3 mu_e = Vec3::Zero(), mu_g = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    mu_e += p.est.Position(k);
    mu_g += p.gt.Position(p.Frame(k));
  }
  mu_e *= inv_n;
  mu_g *= inv_n;
  Mat3 sigma = Mat3::Zero();
  double var_e = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 de = p.est.Position(k) - mu_e;
    sigma += (p.gt.Position(p.Frame(k)) - mu_g) * de.transpose();
    var_e += de.squaredNorm();
  }
  sigma *= inv_n;
  var_e *= inv_n;

  const Eigen::JacobiSVD<Mat3> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d = svd.singularValues();
  int rank = 0;
  for (int k = 0; k < 3; ++k) rank += (d(0) > 0.0 && d(k) > 1e-9 * d(0)) ? 1 : 0;
  Mat3 R = Mat3::Identity();
  Mat3 S = Mat3::Identity();
  if (rank > 0) {
    if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
    R = svd.matrixU() * S * svd.matrixV().transpose();
  }
  double c = 1.0;
  if (with_scale && var_e > 0.0 && rank > 0) c = (d.asDiagonal() * S).trace() / var_e;
  out->T_gt_est = SE3(SO3::FromQuaternion(Quat(R)), mu_g - c * (R * mu_e));
  out->scale = c;
  out->rank = rank;
}

// The least-squares scale of the positions alone: argmin_s sum |s p_e - p_g|^2.
void ScaleOnly(const AssociatedPoses& p, Alignment* out) noexcept {
  double xy = 0.0, xx = 0.0;
  for (std::size_t k = 0; k < p.est.size(); ++k) {
    const Vec3 e = p.est.Position(k);
    xy += e.dot(p.gt.Position(p.Frame(k)));
    xx += e.squaredNorm();
  }
  out->T_gt_est = SE3();
  out->scale = xx > 0.0 ? xy / xx : 1.0;
  out->rank = xx > 0.0 ? 1 : 0;
}

}  // namespace

std::size_t AssociatedPoses::EstimateAt(std::size_t f) const noexcept {
  if (frame == nullptr) return f < est.size() ? f : kNoPose;
  const std::size_t* end = frame + est.size();
  const std::size_t* it = std::lower_bound(frame, end, f);
  return it != end && *it == f ? static_cast<std::size_t>(it - frame) : kNoPose;
}

AssociatedPoses Associate(const TrajectorySpan& traj) noexcept {
  AssociatedPoses p;
  p.gt = PoseArray(traj.gt, traj.gt != nullptr ? traj.n : 0);
  p.est = PoseArray(traj.est, traj.est != nullptr ? traj.n : 0);
  p.t_ns = traj.t_ns;
  return p;
}

Status ValidateTrajectory(const TrajectorySpan& traj) noexcept {
  if (traj.n == 0) return Status(StatusCode::kInvalidArgument, "no poses to evaluate");
  if (traj.est == nullptr) return Status(StatusCode::kInvalidArgument, "no poses", "estimate");
  if (traj.gt == nullptr) return Status(StatusCode::kInvalidArgument, "no poses", "ground_truth");
  return ValidateAssociated(Associate(traj));
}

Status ValidateAssociated(const AssociatedPoses& p) noexcept {
  const std::size_t n_est = p.est.size(), n_gt = p.gt.size();
  if (n_est == 0) return Status(StatusCode::kInvalidArgument, "no poses to evaluate");
  if (!p.est.valid()) return Status(StatusCode::kInvalidArgument, "no poses", "estimate");
  if (n_gt == 0 || !p.gt.valid()) {
    return Status(StatusCode::kInvalidArgument, "no poses", "ground_truth");
  }
  if (p.frame == nullptr && n_est > n_gt) {
    return Status(StatusCode::kInvalidArgument, "more estimated poses than ground-truth frames",
                  "frame", IndexOf(n_gt));
  }
  for (std::size_t i = 0; i < std::max(n_est, n_gt); ++i) {
    if (i < n_est && !p.est.Finite(i)) {
      return Status(StatusCode::kInvalidArgument, "pose is not finite", "estimate", IndexOf(i));
    }
    if (i < n_gt && !p.gt.Finite(i)) {
      return Status(StatusCode::kInvalidArgument, "pose is not finite", "ground_truth", IndexOf(i));
    }
    if (i >= n_est) continue;
    if (p.frame != nullptr && (p.frame[i] >= n_gt || (i > 0 && p.frame[i] <= p.frame[i - 1]))) {
      return Status(StatusCode::kInvalidArgument,
                    "frames must increase strictly and lie inside the ground truth", "frame",
                    IndexOf(i));
    }
    if (p.t_ns != nullptr && i > 0 && p.t_ns[i] < p.t_ns[i - 1]) {
      return Status(StatusCode::kInvalidArgument, "timestamps must not decrease", "timestamps",
                    IndexOf(i));
    }
  }
  return Status::Ok();
}

double PathLength(const PoseArray& poses) noexcept {
  if (!poses.valid()) return 0.0;
  double length = 0.0;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    length += (poses.Position(i) - poses.Position(i - 1)).norm();
  }
  return length;
}

double PathLength(const SE3* poses, std::size_t n) noexcept {
  return poses == nullptr ? 0.0 : PathLength(PoseArray(poses, n));
}

// ---- Alignment ----

const char* AlignModeName(AlignMode mode) noexcept {
  switch (mode) {
    case AlignMode::kNone: return "none";
    case AlignMode::kScale: return "scale";
    case AlignMode::kSE3: return "6dof";
    case AlignMode::kSim3: return "7dof";
  }
  return "none";
}

bool ParseAlignMode(const char* name, AlignMode* out) noexcept {
  if (name == nullptr || out == nullptr) return false;
  for (AlignMode m : {AlignMode::kNone, AlignMode::kScale, AlignMode::kSE3, AlignMode::kSim3}) {
    if (std::strcmp(name, AlignModeName(m)) == 0) {
      *out = m;
      return true;
    }
  }
  return false;
}

Status Align(const AssociatedPoses& poses, AlignMode mode, Alignment* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "alignment");
  SWBA_RETURN_IF_ERROR(ValidateAssociated(poses));
  Alignment a;
  a.mode = mode;
  switch (mode) {
    case AlignMode::kNone: a.rank = 3; break;
    case AlignMode::kScale: ScaleOnly(poses, &a); break;
    case AlignMode::kSE3: Umeyama(poses, false, &a); break;
    case AlignMode::kSim3: Umeyama(poses, true, &a); break;
  }
  *out = a;
  return Status::Ok();
}

Status AlignSE3(const TrajectorySpan& traj, Alignment* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "alignment");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  return Align(Associate(traj), AlignMode::kSE3, out);
}

Mat34 ApplyAlignment(const Alignment& a, const Mat34& T_wc) noexcept {
  const Mat3 R = a.T_gt_est.rotation().Matrix();
  Mat34 m;
  m.leftCols<3>() = R * T_wc.leftCols<3>();
  m.col(3) = R * (a.scale * T_wc.col(3)) + a.T_gt_est.translation();
  return m;
}

// ---- ATE ----

Status ComputeAte(const AssociatedPoses& p, const Alignment& a, AteResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "ate");
  SWBA_RETURN_IF_ERROR(ValidateAssociated(p));
  if (!FinitePose(a.T_gt_est) || !std::isfinite(a.scale)) {
    return Status(StatusCode::kInvalidArgument, "alignment is not finite", "T_gt_est");
  }
  double sum_aligned = 0.0, sum_raw = 0.0, max_aligned = 0.0;
  for (std::size_t k = 0; k < p.est.size(); ++k) {
    const Vec3 p_g = p.gt.Position(p.Frame(k));
    const Vec3 p_e = p.est.Position(k);
    const double e2 = (a.T_gt_est * (a.scale * p_e) - p_g).squaredNorm();
    sum_aligned += e2;
    max_aligned = std::max(max_aligned, e2);
    sum_raw += (p_e - p_g).squaredNorm();
  }
  out->rmse_m = SafeSqrtMean(sum_aligned, p.est.size());
  out->max_m = std::sqrt(max_aligned);
  out->unaligned_rmse_m = SafeSqrtMean(sum_raw, p.est.size());
  return Status::Ok();
}

Status ComputeAte(const TrajectorySpan& traj, const SE3& T_gt_est, AteResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "ate");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  Alignment a;
  a.T_gt_est = T_gt_est;
  return ComputeAte(Associate(traj), a, out);
}

// ---- RPE ----

Status ComputeRpe(const AssociatedPoses& p, const RpeConfig& cfg, double* scratch,
                  std::size_t scratch_size, RpeResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "rpe");
  SWBA_RETURN_IF_ERROR(ValidateAssociated(p));
  SWBA_RETURN_IF_ERROR(CheckScratch(p.gt.size(), scratch, scratch_size));
  const SegmentKind kind = cfg.kind;
  const bool by_frames = kind == SegmentKind::kFrames;
  const double delta = by_frames ? static_cast<double>(cfg.delta_frames)
                       : kind == SegmentKind::kTime ? cfg.delta_s
                                                    : cfg.delta_m;
  if (!std::isfinite(delta) || delta <= 0.0) {
    return Status(StatusCode::kInvalidArgument, "segment length must be positive",
                  by_frames ? "rpe.delta_frames"
                  : kind == SegmentKind::kTime ? "rpe.delta_s"
                                               : "rpe.delta_m");
  }
  if (kind == SegmentKind::kTime && p.t_ns == nullptr) {
    return Status(StatusCode::kInvalidArgument, "time segments need timestamps", "timestamps");
  }
  if (cfg.step == 0) return Status(StatusCode::kInvalidArgument, "step must be >= 1", "rpe.step");
  const double overshoot = std::isfinite(cfg.max_overshoot) && cfg.max_overshoot >= 1.0
                               ? cfg.max_overshoot
                               : 1.5;
  double* dist = scratch;
  CumulativeDistances(p.gt, dist);
  const std::size_t n = p.est.size();

  RpeResult r;
  r.kind = kind;
  r.delta = delta;
  double sum_t2 = 0.0, sum_t = 0.0, sum_pct = 0.0, sum_r2 = 0.0, sum_trace = 0.0, sum_rate = 0.0;
  // Segment "length" of pose k seen from pose i: elapsed time [s] or path length [m].
  auto length = [&](std::size_t i, std::size_t k) {
    return kind == SegmentKind::kTime ? 1e-9 * static_cast<double>(p.t_ns[k] - p.t_ns[i])
                                      : dist[p.Frame(k)] - dist[p.Frame(i)];
  };
  std::size_t j = 0;  // time/distance: the end only moves forward as i does (both monotone)
  for (std::size_t i = 0; i < n; i += cfg.step) {
    double seg;
    if (by_frames) {
      const std::size_t end_frame = p.Frame(i) + cfg.delta_frames;
      if (end_frame >= p.gt.size()) break;  // no later start has an end frame either
      j = p.EstimateAt(end_frame);
      if (j == AssociatedPoses::kNoPose) {
        ++r.skipped;
        continue;
      }
      seg = delta;
    } else {
      if (j <= i) j = i + 1;
      while (j < n && length(i, j) < delta) ++j;
      if (j >= n) break;  // no later start pose can reach delta either
      seg = length(i, j);
      if (seg > overshoot * delta) {
        ++r.skipped;
        continue;
      }
    }
    const RelativeMotion rel = Relative(p, i, j);
    const Mat34 E = Between(rel.gt, rel.est);  // (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j)
    const double t_err = E.col(3).norm();
    const double angle_deg = RotationAngle(E) * kRadToDeg;
    ++r.pairs;
    sum_t2 += t_err * t_err;
    sum_t += t_err;
    sum_r2 += angle_deg * angle_deg;
    sum_trace += TraceAngle(E) * kRadToDeg;
    sum_rate += angle_deg / seg;
    const double gt_len = dist[p.Frame(j)] - dist[p.Frame(i)];
    if (gt_len >= cfg.min_pct_length_m) {
      ++r.pct_pairs;
      sum_pct += 100.0 * t_err / gt_len;
    }
  }
  r.trans_rmse_m = SafeSqrtMean(sum_t2, r.pairs);
  r.trans_mean_m = SafeMean(sum_t, r.pairs);
  r.rot_rmse_deg = SafeSqrtMean(sum_r2, r.pairs);
  r.rot_mean_deg = SafeMean(sum_trace, r.pairs);
  r.rot_deg_per_unit = SafeMean(sum_rate, r.pairs);
  r.trans_pct = SafeMean(sum_pct, r.pct_pairs);
  *out = r;
  return Status::Ok();
}

Status ComputeRpe(const TrajectorySpan& traj, const RpeConfig& cfg, double* scratch,
                  std::size_t scratch_size, RpeResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "rpe");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  return ComputeRpe(Associate(traj), cfg, scratch, scratch_size, out);
}

// ---- KITTI drift ----

DriftConfig DriftConfig::Kitti() noexcept {
  DriftConfig c;
  c.step = 10;
  c.lengths_are_fractions = false;
  c.n_lengths = 8;
  for (std::size_t k = 0; k < 8; ++k) c.lengths[k] = 100.0 * static_cast<double>(k + 1);
  return c;
}

double KittiRotationError(const SE3& pose_error) noexcept {
  return TraceAngle(ToMat34(pose_error));
}

Status ComputeKittiDrift(const AssociatedPoses& p, const DriftConfig& cfg, double* scratch,
                         std::size_t scratch_size, DriftResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "drift");
  SWBA_RETURN_IF_ERROR(ValidateAssociated(p));
  const std::size_t n_gt = p.gt.size();
  SWBA_RETURN_IF_ERROR(CheckScratch(n_gt, scratch, scratch_size));
  if (cfg.step == 0) return Status(StatusCode::kInvalidArgument, "step must be >= 1", "drift.step");
  if (cfg.n_lengths == 0 || cfg.n_lengths > kMaxDriftLengths) {
    return Status(StatusCode::kInvalidArgument, "need 1..kMaxDriftLengths segment lengths",
                  "drift.lengths");
  }
  double* dist = scratch;
  CumulativeDistances(p.gt, dist);
  const double path = dist[n_gt - 1];

  DriftResult r;
  r.n_lengths = cfg.n_lengths;
  for (std::size_t k = 0; k < cfg.n_lengths; ++k) {
    const double len = cfg.lengths_are_fractions ? cfg.lengths[k] * path : cfg.lengths[k];
    if (!std::isfinite(cfg.lengths[k]) || cfg.lengths[k] <= 0.0) {
      return Status(StatusCode::kInvalidArgument, "segment length must be positive",
                    "drift.lengths", IndexOf(k));
    }
    r.length_m[k] = len;
  }
  if (!(path > 0.0)) {  // no motion: no segment has a length; defined 0
    *out = r;
    return Status::Ok();
  }
  double sum_t = 0.0, sum_r = 0.0;
  double sum_t_len[kMaxDriftLengths] = {};
  for (std::size_t first = 0; first < n_gt; first += cfg.step) {
    const std::size_t a = p.EstimateAt(first);
    for (std::size_t k = 0; k < r.n_lengths; ++k) {
      const double len = r.length_m[k];
      // lastFrameFromSegmentLength: the first frame i >= first with dist[i] > dist[first] + len.
      const double* last_it = std::upper_bound(dist + first, dist + n_gt, dist[first] + len);
      if (last_it == dist + n_gt) continue;
      const std::size_t b = p.EstimateAt(static_cast<std::size_t>(last_it - dist));
      if (a == AssociatedPoses::kNoPose || b == AssociatedPoses::kNoPose) {
        ++r.unmatched;
        continue;
      }
      // The devkit's order: E = (T_est_a^-1 T_est_b)^-1 (T_gt_a^-1 T_gt_b).
      const RelativeMotion rel = Relative(p, a, b);
      const Mat34 E = Between(rel.est, rel.gt);
      const double t_err = E.col(3).norm() / len;
      const double r_err = TraceAngle(E) / len;
      sum_t += t_err;
      sum_r += r_err;
      sum_t_len[k] += t_err;
      ++r.length_segments[k];
      ++r.segments;
    }
  }
  r.trans_pct = 100.0 * SafeMean(sum_t, r.segments);
  r.rot_deg_per_m = kRadToDeg * SafeMean(sum_r, r.segments);
  for (std::size_t k = 0; k < r.n_lengths; ++k) {
    r.length_trans_pct[k] = 100.0 * SafeMean(sum_t_len[k], r.length_segments[k]);
  }
  *out = r;
  return Status::Ok();
}

Status ComputeKittiDrift(const TrajectorySpan& traj, const DriftConfig& cfg, double* scratch,
                         std::size_t scratch_size, DriftResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "drift");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  return ComputeKittiDrift(Associate(traj), cfg, scratch, scratch_size, out);
}

Status ComputeTrajectoryMetrics(const TrajectorySpan& traj, const MetricsConfig& cfg,
                                double* scratch, std::size_t scratch_size,
                                TrajectoryMetrics* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "metrics");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  const AssociatedPoses p = Associate(traj);
  TrajectoryMetrics m;
  m.poses = traj.n;
  m.path_length_m = PathLength(p.gt);
  SWBA_RETURN_IF_ERROR(Align(p, AlignMode::kSE3, &m.alignment));
  SWBA_RETURN_IF_ERROR(ComputeAte(p, m.alignment, &m.ate));
  SWBA_RETURN_IF_ERROR(ComputeRpe(p, cfg.rpe, scratch, scratch_size, &m.rpe));
  SWBA_RETURN_IF_ERROR(ComputeKittiDrift(p, cfg.drift, scratch, scratch_size, &m.drift));
  SWBA_RETURN_IF_ERROR(ComputeKittiDrift(p, cfg.kitti, scratch, scratch_size, &m.kitti));
  *out = m;
  return Status::Ok();
}

}  // namespace swba::report
