#include "firmware_like/report/trajectory_metrics.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <climits>
#include <cmath>

namespace swba::report {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

int IndexOf(std::size_t i) noexcept {
  return i > static_cast<std::size_t>(INT_MAX) ? INT_MAX : static_cast<int>(i);
}

bool FinitePose(const SE3& T) noexcept {
  return T.translation().allFinite() && T.rotation().quaternion().coeffs().allFinite();
}

// Relative pose error E = (T_a^-1 T_b)_gt^-1 (T_a^-1 T_b)_est.
SE3 RelativeError(const TrajectorySpan& traj, std::size_t a, std::size_t b) noexcept {
  const SE3 rel_gt = traj.gt[a].Inverse() * traj.gt[b];
  const SE3 rel_est = traj.est[a].Inverse() * traj.est[b];
  return rel_gt.Inverse() * rel_est;
}

// dist[i] = ground-truth path length from frame 0 to frame i (the devkit's
// trajectoryDistances: summed in the same order, so the segment ends agree).
void CumulativeDistances(const TrajectorySpan& traj, double* dist) noexcept {
  dist[0] = 0.0;
  for (std::size_t i = 1; i < traj.n; ++i) {
    dist[i] = dist[i - 1] + (traj.gt[i].translation() - traj.gt[i - 1].translation()).norm();
  }
}

Status CheckScratch(const TrajectorySpan& traj, const double* scratch,
                    std::size_t scratch_size) noexcept {
  if (scratch == nullptr || scratch_size < MetricsScratchSize(traj.n)) {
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

}  // namespace

Status ValidateTrajectory(const TrajectorySpan& traj) noexcept {
  if (traj.n == 0) return Status(StatusCode::kInvalidArgument, "no poses to evaluate");
  if (traj.est == nullptr) return Status(StatusCode::kInvalidArgument, "no poses", "estimate");
  if (traj.gt == nullptr) return Status(StatusCode::kInvalidArgument, "no poses", "ground_truth");
  for (std::size_t i = 0; i < traj.n; ++i) {
    if (!FinitePose(traj.est[i])) {
      return Status(StatusCode::kInvalidArgument, "pose is not finite", "estimate", IndexOf(i));
    }
    if (!FinitePose(traj.gt[i])) {
      return Status(StatusCode::kInvalidArgument, "pose is not finite", "ground_truth", IndexOf(i));
    }
    if (traj.t_ns != nullptr && i > 0 && traj.t_ns[i] < traj.t_ns[i - 1]) {
      return Status(StatusCode::kInvalidArgument, "timestamps must not decrease", "timestamps",
                    IndexOf(i));
    }
  }
  return Status::Ok();
}

double PathLength(const SE3* poses, std::size_t n) noexcept {
  if (poses == nullptr) return 0.0;
  double length = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    length += (poses[i].translation() - poses[i - 1].translation()).norm();
  }
  return length;
}

// Umeyama, "Least-squares estimation of transformation parameters between two point
// patterns", PAMI 1991, eqs. 34-41 with c = 1:
//   mu_e, mu_g the centroids, Sigma = 1/n sum (p_g - mu_g)(p_e - mu_e)^T = U D V^T,
//   S = diag(1, 1, det(U) det(V)),  R = U S V^T,  t = mu_g - R mu_e.
Status AlignSE3(const TrajectorySpan& traj, Alignment* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "alignment");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  const double inv_n = 1.0 / static_cast<double>(traj.n);
  Vec3 mu_e = Vec3::Zero(), mu_g = Vec3::Zero();
  for (std::size_t i = 0; i < traj.n; ++i) {
    mu_e += traj.est[i].translation();
    mu_g += traj.gt[i].translation();
  }
  mu_e *= inv_n;
  mu_g *= inv_n;
  Mat3 sigma = Mat3::Zero();
  for (std::size_t i = 0; i < traj.n; ++i) {
    sigma += (traj.gt[i].translation() - mu_g) * (traj.est[i].translation() - mu_e).transpose();
  }
  sigma *= inv_n;

  const Eigen::JacobiSVD<Mat3> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d = svd.singularValues();
  int rank = 0;
  for (int k = 0; k < 3; ++k) rank += (d(0) > 0.0 && d(k) > 1e-9 * d(0)) ? 1 : 0;
  Mat3 R = Mat3::Identity();
  if (rank > 0) {
    Mat3 S = Mat3::Identity();
    if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0.0) S(2, 2) = -1.0;
    R = svd.matrixU() * S * svd.matrixV().transpose();
  }
  const SO3 rot = SO3::FromQuaternion(Quat(R));
  out->T_gt_est = SE3(rot, mu_g - rot * mu_e);
  out->rank = rank;
  return Status::Ok();
}

Status ComputeAte(const TrajectorySpan& traj, const SE3& T_gt_est, AteResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "ate");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  if (!FinitePose(T_gt_est)) {
    return Status(StatusCode::kInvalidArgument, "alignment is not finite", "T_gt_est");
  }
  double sum_aligned = 0.0, sum_raw = 0.0, max_aligned = 0.0;
  for (std::size_t i = 0; i < traj.n; ++i) {
    const Vec3& p_g = traj.gt[i].translation();
    const Vec3& p_e = traj.est[i].translation();
    const double e2 = (T_gt_est * p_e - p_g).squaredNorm();
    sum_aligned += e2;
    max_aligned = std::max(max_aligned, e2);
    sum_raw += (p_e - p_g).squaredNorm();
  }
  out->rmse_m = SafeSqrtMean(sum_aligned, traj.n);
  out->max_m = std::sqrt(max_aligned);
  out->unaligned_rmse_m = SafeSqrtMean(sum_raw, traj.n);
  return Status::Ok();
}

Status ComputeRpe(const TrajectorySpan& traj, const RpeConfig& cfg, double* scratch,
                  std::size_t scratch_size, RpeResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "rpe");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  SWBA_RETURN_IF_ERROR(CheckScratch(traj, scratch, scratch_size));
  const bool by_time = cfg.kind == SegmentKind::kTime;
  const double delta = by_time ? cfg.delta_s : cfg.delta_m;
  if (!std::isfinite(delta) || delta <= 0.0) {
    return Status(StatusCode::kInvalidArgument, "segment length must be positive",
                  by_time ? "rpe.delta_s" : "rpe.delta_m");
  }
  if (by_time && traj.t_ns == nullptr) {
    return Status(StatusCode::kInvalidArgument, "time segments need timestamps", "timestamps");
  }
  if (cfg.step == 0) return Status(StatusCode::kInvalidArgument, "step must be >= 1", "rpe.step");
  const double overshoot = std::isfinite(cfg.max_overshoot) && cfg.max_overshoot >= 1.0
                               ? cfg.max_overshoot
                               : 1.5;
  double* dist = scratch;
  CumulativeDistances(traj, dist);

  RpeResult r;
  r.kind = cfg.kind;
  r.delta = delta;
  double sum_t2 = 0.0, sum_pct = 0.0, sum_r2 = 0.0, sum_rate = 0.0;
  // Segment "length" of frame k seen from frame i: elapsed time [s] or path length [m].
  auto length = [&](std::size_t i, std::size_t k) {
    return by_time ? 1e-9 * static_cast<double>(traj.t_ns[k] - traj.t_ns[i]) : dist[k] - dist[i];
  };
  std::size_t j = 0;  // the segment end only moves forward as i does (both are monotone)
  for (std::size_t i = 0; i < traj.n; i += cfg.step) {
    if (j <= i) j = i + 1;
    while (j < traj.n && length(i, j) < delta) ++j;
    if (j >= traj.n) break;  // no later start frame can reach delta either
    const double seg = length(i, j);
    if (seg > overshoot * delta) {
      ++r.skipped;
      continue;
    }
    const SE3 E = RelativeError(traj, i, j);
    const double t_err = E.translation().norm();
    const double angle_deg = E.rotation().Log().norm() * kRadToDeg;
    ++r.pairs;
    sum_t2 += t_err * t_err;
    sum_r2 += angle_deg * angle_deg;
    sum_rate += angle_deg / seg;
    const double gt_len = dist[j] - dist[i];
    if (gt_len >= cfg.min_pct_length_m) {
      ++r.pct_pairs;
      sum_pct += 100.0 * t_err / gt_len;
    }
  }
  r.trans_rmse_m = SafeSqrtMean(sum_t2, r.pairs);
  r.rot_rmse_deg = SafeSqrtMean(sum_r2, r.pairs);
  r.rot_deg_per_unit = SafeMean(sum_rate, r.pairs);
  r.trans_pct = SafeMean(sum_pct, r.pct_pairs);
  *out = r;
  return Status::Ok();
}

DriftConfig DriftConfig::Kitti() noexcept {
  DriftConfig c;
  c.step = 10;
  c.lengths_are_fractions = false;
  c.n_lengths = 8;
  for (std::size_t k = 0; k < 8; ++k) c.lengths[k] = 100.0 * static_cast<double>(k + 1);
  return c;
}

double KittiRotationError(const SE3& pose_error) noexcept {
  const Mat3 R = pose_error.rotation().Matrix();
  const double d = 0.5 * (R(0, 0) + R(1, 1) + R(2, 2) - 1.0);
  return std::acos(std::max(std::min(d, 1.0), -1.0));
}

Status ComputeKittiDrift(const TrajectorySpan& traj, const DriftConfig& cfg, double* scratch,
                         std::size_t scratch_size, DriftResult* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "drift");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  SWBA_RETURN_IF_ERROR(CheckScratch(traj, scratch, scratch_size));
  if (cfg.step == 0) return Status(StatusCode::kInvalidArgument, "step must be >= 1", "drift.step");
  if (cfg.n_lengths == 0 || cfg.n_lengths > kMaxDriftLengths) {
    return Status(StatusCode::kInvalidArgument, "need 1..kMaxDriftLengths segment lengths",
                  "drift.lengths");
  }
  double* dist = scratch;
  CumulativeDistances(traj, dist);
  const double path = dist[traj.n - 1];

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
  for (std::size_t first = 0; first < traj.n; first += cfg.step) {
    for (std::size_t k = 0; k < r.n_lengths; ++k) {
      const double len = r.length_m[k];
      // lastFrameFromSegmentLength: the first frame i >= first with dist[i] > dist[first] + len.
      const double* last_it = std::upper_bound(dist + first, dist + traj.n, dist[first] + len);
      if (last_it == dist + traj.n) continue;
      const std::size_t last = static_cast<std::size_t>(last_it - dist);
      const SE3 E = RelativeError(traj, first, last);
      const double t_err = E.translation().norm() / len;
      const double r_err = KittiRotationError(E) / len;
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

Status ComputeTrajectoryMetrics(const TrajectorySpan& traj, const MetricsConfig& cfg,
                                double* scratch, std::size_t scratch_size,
                                TrajectoryMetrics* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "metrics");
  SWBA_RETURN_IF_ERROR(ValidateTrajectory(traj));
  TrajectoryMetrics m;
  m.poses = traj.n;
  m.path_length_m = PathLength(traj.gt, traj.n);
  SWBA_RETURN_IF_ERROR(AlignSE3(traj, &m.alignment));
  SWBA_RETURN_IF_ERROR(ComputeAte(traj, m.alignment.T_gt_est, &m.ate));
  SWBA_RETURN_IF_ERROR(ComputeRpe(traj, cfg.rpe, scratch, scratch_size, &m.rpe));
  SWBA_RETURN_IF_ERROR(ComputeKittiDrift(traj, cfg.drift, scratch, scratch_size, &m.drift));
  *out = m;
  return Status::Ok();
}

}  // namespace swba::report
