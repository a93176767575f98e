#include "firmware_like/report/odometry_eval.hpp"

namespace swba::report {

Status EvaluateOdometry(const AssociatedPoses& poses, const OdometryConfig& cfg, Mat34* gt_work,
                        std::size_t gt_work_size, Mat34* est_work, std::size_t est_work_size,
                        double* scratch, std::size_t scratch_size, OdometryMetrics* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "no output", "odometry");
  SWBA_RETURN_IF_ERROR(ValidateAssociated(poses));
  const std::size_t n_gt = poses.gt.size(), n_est = poses.est.size();
  if (gt_work == nullptr || gt_work_size < n_gt) {
    return Status(StatusCode::kInvalidArgument, "buffer smaller than the ground truth", "gt_work");
  }
  if (est_work == nullptr || est_work_size < n_est) {
    return Status(StatusCode::kInvalidArgument, "buffer smaller than the estimate", "est_work");
  }
  if (cfg.rpe_delta_frames == 0) {
    return Status(StatusCode::kInvalidArgument, "must be >= 1", "rpe_delta_frames");
  }

  // 1. Relative to the first estimated pose and to the ground truth at its frame.
  const Mat34 gt_base = InverseAffine(poses.gt[poses.Frame(0)]);
  const Mat34 est_base = InverseAffine(poses.est[0]);
  for (std::size_t f = 0; f < n_gt; ++f) gt_work[f] = Compose(gt_base, poses.gt[f]);
  for (std::size_t k = 0; k < n_est; ++k) est_work[k] = Compose(est_base, poses.est[k]);
  AssociatedPoses rel = poses;
  rel.gt = PoseArray(gt_work, n_gt);
  rel.est = PoseArray(est_work, n_est);
  // A singular first pose turns the relative poses non-finite: caught here, by index.
  SWBA_RETURN_IF_ERROR(ValidateAssociated(rel));

  OdometryMetrics m;
  m.gt_frames = n_gt;
  m.est_poses = n_est;
  // 2. Alignment; ATE with it, then the aligned estimate for the relative metrics (a
  // rigid alignment cancels in them, a scale does not).
  SWBA_RETURN_IF_ERROR(Align(rel, cfg.align, &m.alignment));
  SWBA_RETURN_IF_ERROR(ComputeAte(rel, m.alignment, &m.ate));
  if (cfg.align != AlignMode::kNone) {
    for (std::size_t k = 0; k < n_est; ++k) est_work[k] = ApplyAlignment(m.alignment, est_work[k]);
  }

  // 3. Sub-sequence errors and frame-to-frame RPE on the aligned estimate.
  SWBA_RETURN_IF_ERROR(ComputeKittiDrift(rel, cfg.subsequences, scratch, scratch_size, &m.subsequences));
  m.t_err_pct = m.subsequences.trans_pct;
  m.r_err_deg_per_100m = 100.0 * m.subsequences.rot_deg_per_m;
  RpeConfig rpe;
  rpe.kind = SegmentKind::kFrames;
  rpe.delta_frames = cfg.rpe_delta_frames;
  SWBA_RETURN_IF_ERROR(ComputeRpe(rel, rpe, scratch, scratch_size, &m.rpe));

  const std::size_t first = poses.Frame(0), last = poses.Frame(n_est - 1);
  for (std::size_t f = first + 1; f <= last; ++f) {
    m.path_length_m += (gt_work[f].col(3) - gt_work[f - 1].col(3)).norm();
  }
  m.end_error_m = (est_work[n_est - 1].col(3) - gt_work[last].col(3)).norm();
  m.end_error_pct = m.path_length_m > 0.0 ? 100.0 * m.end_error_m / m.path_length_m : 0.0;
  *out = m;
  return Status::Ok();
}

}  // namespace swba::report
