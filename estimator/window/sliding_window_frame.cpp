// One frame of the sliding-window estimator (see sliding_window.hpp): ProcessFrame and its
// steps, in the order they run:
//   1. ValidateObservations: reject or demote bad observations, each with a counter;
//   2. GatherTracked: the observations of landmarks in the pool, for the pose tracker;
//   3. TrackFrame: the pose-only solve from the prediction, the degraded and motion-gate
//      decisions, the retry from the front-end's motion (RetrackFromFrontendMotion), the
//      inlier flags again at the prediction when degraded (ReflagAtPrediction), and which
//      tracked observations a new keyframe takes (MarkAttachments);
//   4. NeedKeyframe, AddKeyframe: the keyframe decision, and for a keyframe making room,
//      insertion, the window solve and the outlier gate;
//   5. UpdateFrameState: the state the next frame's tests and prediction start from.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "estimator/window/sliding_window.hpp"

namespace swba {

namespace {
// A frame is tracked again from the front-end's motion only when that motion agrees with
// the prediction's rotation within this [rad] (RetrackFromFrontendMotion).
constexpr double kFrontendMotionMaxRotation = 0.05;
// ... and when its step is no longer than kFrontendMotionMaxSpeedup times the predicted
// step plus kFrontendMotionSlackSigmas of the motion model's translation sigma over the
// frame interval: the rig may have slowed, stopped, turned back or sped up, not jumped.
constexpr double kFrontendMotionMaxSpeedup = 2.0;
constexpr double kFrontendMotionSlackSigmas = 10.0;

// The tracked pose's innovation against the prediction, normalised by its covariance:
// e = Log(T_cw T_pred^-1) is the difference of two estimates, the prediction (information
// H_p = L^T L) and what the images alone say (H_o), so Cov(e) = H_p^-1 + H_o^-1 and
//   chi2 = e^T (H_p^-1 + H_o^-1)^-1 e,   (H_p^-1 + H_o^-1)^-1 = H_p - H_p (H_p + H_o)^-1 H_p
// (no inverse of H_o, which is singular when the images leave a direction free). Along a
// direction the images do not pin the solve stays at the prediction and adds nothing;
// along one they pin it is the prior's chi-square.
double InnovationChi2(const Vec6& e, const Mat6& L, const Mat6& H_o) noexcept {
  const Mat6 H_p = L.transpose() * L;
  const Vec6 He = H_p * e;
  const Mat6 H = H_p + H_o;
  const Vec6 x = H.ldlt().solve(He);
  const double chi2 = e.dot(He) - He.dot(x);
  return std::isfinite(chi2) ? std::fmax(chi2, 0.0) : 0.0;
}
}  // namespace

FrameResult SlidingWindowEstimator::SkipFrame(std::int64_t timestamp_ns) noexcept {
  FrameResult res;
  res.timestamp_ns = timestamp_ns;
  res.quality = PoseQuality::kDegraded;
  ++health_.frames;
  ++health_.skipped_frames;
  if (initialized_) res.T_wc = PredictPose(timestamp_ns);
  return res;
}

FrameResult SlidingWindowEstimator::ProcessFrame(const FrameObservations& f, NowFn now,
                                                 void* now_ctx, std::int64_t deadline_ns) noexcept {
  FrameResult res;
  res.timestamp_ns = f.timestamp_ns;
  ++health_.frames;
  if (!initialized_) {
    res.quality = PoseQuality::kDegraded;
    return res;
  }
  FrameTrack tk;
  tk.n_valid = ValidateObservations(f);
  const SE3 T_pred_wc = PredictPose(f.timestamp_ns);
  tk.T_cw = T_pred_wc.Inverse();
  tk.n_track = GatherTracked(f, tk.n_valid);
  const bool first = num_kf_ == 0;
  if (!first) TrackFrame(f, T_pred_wc, &tk);
  res.motion_chi2 = tk.motion_chi2;
  ++frames_since_kf_;
  if (first || NeedKeyframe(tk)) {
    res.termination = AddKeyframe(f, tk, now, now_ctx, deadline_ns);
    res.keyframe = true;
    tk.T_cw = kf_[num_kf_ - 1].T_cw;
    frames_since_kf_ = 0;
  }
  res.T_wc = tk.T_cw.Inverse();
  res.tracked = tk.inliers;
  const bool flagged = tk.degraded || tk.jumped;
  res.quality = first ? PoseQuality::kInitial : (flagged ? PoseQuality::kDegraded : PoseQuality::kGood);
  if (cfg_.pose_covariance) FrameCovariance(tk, &res);
  UpdateFrameState(f.timestamp_ns, res.T_wc, first, tk);
  return res;
}

std::uint32_t SlidingWindowEstimator::ValidateObservations(const FrameObservations& f) noexcept {
  // frame_valid_ holds the index of each accepted observation; its top bit marks one
  // demoted to mono. A frame cannot hold more observations than the per-frame scratch
  // (kMaxFeatures): FrameObservations refuses the excess at its producer.
  static_assert(decltype(f.observations)::kCapacity == kMaxFeatures, "per-frame scratch size");
  std::uint32_t n_valid = 0;
  for (std::uint32_t i = 0; i < f.observations.size(); ++i) {
    const StereoObservation& o = f.observations[i];
    if (!std::isfinite(o.u_left) || !std::isfinite(o.v_left) || std::isinf(o.u_right)) {
      ++health_.rejected_nonfinite;
      continue;
    }
    if (!cam_.InImage(o.u_left, o.v_left)) {
      ++health_.rejected_out_of_image;
      continue;
    }
    bool duplicate = false;
    for (std::uint32_t v = 0; v < n_valid && !duplicate; ++v) {
      duplicate = f.observations[frame_valid_[v] & 0x7fffffffu].track_id == o.track_id;
    }
    if (duplicate) {
      ++health_.rejected_duplicate;
      continue;
    }
    std::uint32_t code = i;
    if (o.stereo() && (!(o.u_left - o.u_right > 0.0) || !cam_.InImage(o.u_right, o.v_left))) {
      code |= 0x80000000u;
      ++health_.demoted_to_mono;
    }
    frame_valid_[n_valid++] = code;
  }
  return n_valid;
}

std::uint32_t SlidingWindowEstimator::GatherTracked(const FrameObservations& f,
                                                    std::uint32_t n_valid) noexcept {
  // Per valid observation its landmark's handle (invalid: a new track) and, for those of
  // landmarks in the pool, a tracking observation; all attached until TrackFrame says not.
  std::uint32_t n_track = 0;
  for (std::uint32_t v = 0; v < n_valid; ++v) {
    const StereoObservation& o = f.observations[frame_valid_[v] & 0x7fffffffu];
    track_handles_[v] = MapFind(o.track_id);
    attach_[v] = kAttach;
    const Landmark* lm = pool_.Get(track_handles_[v]);
    if (lm == nullptr) {
      track_handles_[v] = Handle{};
      continue;
    }
    TrackingObservation& t = track_obs_[n_track++];
    t.X = lm->X;
    t.stereo = (frame_valid_[v] & 0x80000000u) == 0 && o.stereo();
    t.z = Vec3(o.u_left, o.v_left, t.stereo ? o.u_right : 0.0);
  }
  return n_track;
}

PoseTrackerOptions SlidingWindowEstimator::TrackerOptions() const noexcept {
  PoseTrackerOptions po;
  po.max_iterations = cfg_.tracking_iterations;
  po.sigma_px = cfg_.sigma_px;
  po.loss = cfg_.loss;
  po.chi2_stereo = cfg_.chi2_stereo;
  po.chi2_mono = cfg_.chi2_mono;
  return po;
}

std::uint32_t SlidingWindowEstimator::NearInliers(const SE3& T_cw, std::uint32_t n_track) const noexcept {
  // The inliers nearer than max_depth_m: the ones that fix the position. A point the
  // window solve moved out to hundreds of metres (a far facade matched at a 1 px disparity
  // floor does) fits any translation, so it tracks on through a jump.
  std::uint32_t near = 0;
  for (std::uint32_t k = 0; k < n_track; ++k) {
    near += track_obs_[k].inlier && (T_cw * track_obs_[k].X).z() < cfg_.max_depth_m ? 1u : 0u;
  }
  return near;
}

bool SlidingWindowEstimator::TooFewInliers(std::uint32_t all, std::uint32_t near) const noexcept {
  // Degraded: too few inliers, or a collapse of the tracked landmarks to a small inlier
  // fraction (a kidnapping into a similar-looking place leaves a few chance inliers of a
  // wrong motion among many tracks that no longer fit), of all of them or of the near
  // ones (a jump in a pool full of points at infinity keeps those).
  const double frac = cfg_.min_inlier_fraction;
  return all < cfg_.min_tracked ||
         static_cast<double>(all) < frac * static_cast<double>(prev_inliers_) ||
         static_cast<double>(near) < frac * static_cast<double>(prev_near_inliers_);
}

bool SlidingWindowEstimator::MotionGated(double chi2) const noexcept {
  // Enough inliers, but the pose jumped where no motion the prior allows could take it
  // (measured over 20,000 soak frames: after two good frames, normal frames of every
  // scenario stay below 23 but for two at 64 and 67 with 15-23 inliers; the kidnappings
  // of leave_view land at 58-720). The images may be right (a jump followed) or fit a wrong
  // pose (a far wall: rotation and translation trade), and the frame cannot tell which;
  // it keeps the tracked pose, and says so. Over two frames in a row the sum is tested:
  // a tracker held back by its prior follows a jump over two frames (a 32-landmark pool:
  // 16 then 43, 41 then 30), which normal frames, below 23, do not reach.
  return cfg_.max_motion_chi2 > 0.0 && good_run_ >= 2 &&
         (chi2 > cfg_.max_motion_chi2 ||
          (good_run_ >= 3 && chi2 + prev_motion_chi2_ > cfg_.max_motion_chi2));
}

void SlidingWindowEstimator::TrackFrame(const FrameObservations& f, const SE3& T_pred_wc,
                                        FrameTrack* tk) noexcept {
  const double dt = have_last_ ? static_cast<double>(f.timestamp_ns - last_t_) * 1e-9 : 0.05;
  const PoseTrackerOptions po = TrackerOptions();
  // The first frame after a start or a reset has no velocity to predict from: its
  // "prediction" is the last pose, and a prior there assumes standing still. At 3.6 m per
  // frame that prior (0.15 m at 0.3 s) held the first step of KITTI to 0.66 of its length
  // and the constant-velocity model carried the error on. So that frame is tracked from
  // the last pose without a prior (the images alone; the motion gate needs two good
  // frames anyway), and its pose gives the velocity the next prediction starts from.
  const Mat6 L_pred =
      HaveVelocity() ? PriorSqrtInfo(dt * cfg_.tracking_prior_scale) : Mat6::Zero();
  const std::uint32_t n_track = tk->n_track;
  const PoseTrackerResult tr = TrackPose(cam_, track_obs_, n_track, tk->T_cw, L_pred, po, &tk->T_cw);
  tk->inliers = tr.inliers;
  tk->info = tr.info_obs + L_pred.transpose() * L_pred;
  tk->motion_chi2 = InnovationChi2((tk->T_cw * T_pred_wc).Log(), L_pred, tr.info_obs);
  health_.tracking_outliers += n_track - tk->inliers;
  tk->near_inliers = NearInliers(tk->T_cw, n_track);
  tk->degraded = TooFewInliers(tk->inliers, tk->near_inliers);
  bool gate = !tk->degraded && MotionGated(tk->motion_chi2);
  if ((tk->degraded || gate) && RetrackFromFrontendMotion(f, T_pred_wc, L_pred, po, tk)) gate = false;
  if (tk->degraded) {
    ReflagAtPrediction(T_pred_wc, tk);
  } else if (gate) {
    tk->jumped = true;
    ++health_.motion_gate_frames;
  }
  MarkAttachments(*tk);
}

bool SlidingWindowEstimator::RetrackFromFrontendMotion(const FrameObservations& f,
                                                       const SE3& T_pred_wc, const Mat6& L_pred,
                                                       const PoseTrackerOptions& po,
                                                       FrameTrack* tk) noexcept {
  // The prediction may be what failed (a reversal or a stop at speed: the prediction is
  // metres off, and the tracker converges to a few chance inliers or to the right pose
  // that the gate then flags): the front-end measured this frame's motion from its own
  // tracks. Tracked again from there, without the prior that contradicts it; kept when
  // that tracks. Only for a surprise in translation: the rotation of the prediction is
  // what a kidnapping breaks (the soak's land 0.2-0.4 rad off it, a reversal on KITTI at
  // 3-8 mrad), and where the images may fit a wrong pose the gate stays the judge.
  SE3 T_alt = SE3(SO3::FromMatrix(f.motion_R), f.motion_t) * last_T_wc_.Inverse();
  if (!(f.motion_valid && have_last_ && f.motion_from_ns == last_t_ &&
        (T_alt * T_pred_wc).Log().tail<3>().norm() < kFrontendMotionMaxRotation)) {
    return false;
  }
  // Nor when the front-end's step is far longer than any the rig could have made: that is
  // the front-end tracking an alias (a kidnapping along a wall whose texture repeats lands
  // a few metres from a copy of the place, and the tracks follow the copy: measured 3.5 m
  // in one frame against a predicted 0.075 m, texture_rich), which the images cannot tell
  // from the place itself. Without a velocity there is no predicted step to compare with.
  if (HaveVelocity()) {
    const double dt = static_cast<double>(f.timestamp_ns - last_t_) * 1e-9;
    const double step_pred = (last_T_wc_.Inverse() * T_pred_wc).translation().norm();
    const double slack = kFrontendMotionSlackSigmas * cfg_.motion_sigma_t * cfg_.tracking_prior_scale * dt;
    if (f.motion_t.norm() > kFrontendMotionMaxSpeedup * step_pred + slack) return false;
  }
  const std::uint32_t n_track = tk->n_track;
  const PoseTrackerResult ta = TrackPose(cam_, track_obs_, n_track, T_alt, Mat6::Zero(), po, &T_alt);
  const std::uint32_t near_alt = NearInliers(T_alt, n_track);
  // Else the degraded path decides the inlier flags again, at the prediction.
  if (TooFewInliers(ta.inliers, near_alt) || ta.inliers < tk->inliers) return false;
  health_.tracking_outliers -= n_track - tk->inliers;
  health_.tracking_outliers += n_track - ta.inliers;
  tk->T_cw = T_alt;
  tk->inliers = ta.inliers;
  tk->near_inliers = near_alt;
  tk->info = ta.info_obs;
  tk->motion_chi2 = InnovationChi2((tk->T_cw * T_pred_wc).Log(), L_pred, ta.info_obs);
  tk->degraded = false;
  tk->from_frontend = true;
  ++health_.frontend_motion_frames;
  return true;
}

void SlidingWindowEstimator::ReflagAtPrediction(const SE3& T_pred_wc, FrameTrack* tk) noexcept {
  // Too few inliers: the solved pose is not trusted, the prediction is used. The inlier
  // flags were decided at the solved pose, so they are decided again at the prediction: a
  // handful of wrong matches that a pose fitted to them lets through would otherwise be
  // attached to the new keyframe, whose only other constraint is the motion factor, and the
  // window solve would turn the keyframe towards them (measured: 0.05 rad of yaw from one
  // such match per frame over a 6-frame loss, kept for the rest of the run;
  // tests/test_window.cpp "every track is lost").
  tk->T_cw = T_pred_wc.Inverse();
  ++health_.degraded_frames;
  for (std::uint32_t k = 0; k < tk->n_track; ++k) {
    TrackingObservation& t = track_obs_[k];
    double chi2 = 0.0;
    t.inlier = ReprojectionChi2(cam_, tk->T_cw, t.X, t.z, t.stereo, cfg_.sigma_px, &chi2) &&
               chi2 <= (t.stereo ? cfg_.chi2_stereo : cfg_.chi2_mono);
  }
}

void SlidingWindowEstimator::MarkAttachments(const FrameTrack& tk) noexcept {
  // Tracking outliers are not attached to a new keyframe, unless near enough. Widened only
  // where the tracked pose is well supported: on a good frame with at least 3 x min_tracked
  // inliers. In a starved pool (32 landmarks, leave_view brutal soak segments) the wider
  // attach moved the window enough that 2 of 14 kidnappings went unflagged (two-frame
  // chi-square 46.6 against the gate of 50).
  const bool widen = !tk.degraded && !tk.jumped && cfg_.attach_chi2_scale > 1.0 &&
                     tk.inliers >= 3 * cfg_.min_tracked;
  std::uint32_t t = 0;
  for (std::uint32_t v = 0; v < tk.n_valid; ++v) {
    if (!track_handles_[v].valid()) continue;
    const TrackingObservation& to = track_obs_[t++];
    if (to.inlier) continue;
    // to.chi2 is at the tracked pose, which a frame that is neither degraded nor jumped keeps.
    const bool attach = widen && to.chi2 <= cfg_.attach_chi2_scale * (to.stereo ? cfg_.chi2_stereo : cfg_.chi2_mono);
    attach_[v] = attach ? kAttachBeyondGate : kNotAttached;
  }
}

bool SlidingWindowEstimator::NeedKeyframe(const FrameTrack& tk) const noexcept {
  // A keyframe when the frame is degraded (with observations), the tracked ratio drops, the
  // median parallax over the tracked inliers seen in the last keyframe grows, or the
  // maximum interval passed.
  const Keyframe& last = kf_[num_kf_ - 1];
  const double ratio = last.observations_at_insert > 0
                           ? static_cast<double>(tk.inliers) / last.observations_at_insert
                           : 0.0;
  double med = 0.0;
  std::uint32_t cnt = 0;
  double vals[kMaxFeatures];
  std::uint32_t t = 0;
  for (std::uint32_t v = 0; v < tk.n_valid; ++v) {
    if (!track_handles_[v].valid()) continue;
    const TrackingObservation& to = track_obs_[t++];
    if (!to.inlier) continue;
    const Landmark* lm = pool_.Get(track_handles_[v]);
    if (lm == nullptr) continue;
    for (const LandmarkObs& lo : lm->obs) {
      if (lo.kf_id == last.id) vals[cnt++] = (lo.z.head<2>() - to.z.head<2>()).norm();
    }
  }
  if (cnt > 0) {
    std::nth_element(vals, vals + cnt / 2, vals + cnt);
    med = vals[cnt / 2];
  }
  return (tk.degraded && tk.n_valid > 0) || ratio < cfg_.min_tracked_ratio ||
         med > cfg_.min_parallax_px || frames_since_kf_ >= cfg_.max_frame_gap;
}

Termination SlidingWindowEstimator::AddKeyframe(const FrameObservations& f, const FrameTrack& tk,
                                                NowFn now, void* now_ctx,
                                                std::int64_t deadline_ns) noexcept {
  if (num_kf_ >= cfg_.max_keyframes) {
    if (cfg_.mode == WindowMode::kFixed) {
      DropOldestKeyframe();
    } else {
      MarginalizeOldestKeyframe();
    }
  }
  InsertKeyframe(f, tk.T_cw, tk.n_valid, tk.from_frontend);
  if (num_kf_ < 2) {
    // The first keyframe is the gauge: relative to it, it is known exactly.
    newest_kf_cov_.setZero();
    newest_kf_cov_valid_ = true;
    return Termination::kNotRun;
  }
  const Termination t = SolveWindow(now, now_ctx, deadline_ns);
  RemoveOutliers();
  if (cfg_.pose_covariance) UpdateKeyframeCovariance();
  return t;
}

Status SlidingWindowEstimator::KeyframeRelativeInformation(std::uint32_t i, std::uint32_t j, SE3* T_i_j,
                                                          Mat6* information) noexcept {
  if (i >= num_kf_ || j >= num_kf_ || i == j) {
    return Status(StatusCode::kOutOfRange, "two different keyframes of the window", i >= num_kf_ ? "i" : "j",
                  static_cast<int>(i >= num_kf_ ? i : j));
  }
  BuildProblem();
  Mat12 C;
  if (!solver_.PosePairCovariance(&problem_, i, j, &C)) {
    return Status(StatusCode::kNumericalFailure, "window marginal not positive definite", "window");
  }
  // r = Log(Z^-1 T_i T_j^-1) at Z = T_i T_j^-1 (T = T_cw): r ~= Ad_{Z^-1} d_i - d_j, the
  // RelativePoseFactor Jacobians at r = 0 (factors.hpp); Cov(r) = J C J^T.
  const SE3 Z = kf_[i].T_cw * kf_[j].T_cw.Inverse();
  Eigen::Matrix<double, 6, 12> J;
  J.leftCols<6>() = Z.Inverse().Adjoint();
  J.rightCols<6>() = -Mat6::Identity();
  const Mat6 cov_r = J * C * J.transpose();
  const Eigen::LLT<Mat6> llt(0.5 * (cov_r + cov_r.transpose()));
  if (llt.info() != Eigen::Success) {
    return Status(StatusCode::kNumericalFailure, "relative covariance not positive definite", "window");
  }
  const Mat6 info = llt.solve(Mat6::Identity());
  if (!info.allFinite()) return Status(StatusCode::kNumericalFailure, "relative information not finite", "window");
  *information = 0.5 * (info + info.transpose());
  *T_i_j = Z;
  return Status::Ok();
}

void SlidingWindowEstimator::UpdateKeyframeCovariance() noexcept {
  // The window as it stands after the outlier gate, at the solved state: the newest
  // keyframe's marginal (BaSolver::PoseCovariance, docs/estimator.md).
  BuildProblem();
  newest_kf_cov_valid_ = solver_.PoseCovariance(&problem_, num_kf_ - 1, &newest_kf_cov_);
}

void SlidingWindowEstimator::FrameCovariance(const FrameTrack& tk, FrameResult* res) const noexcept {
  // A keyframe: its marginal. A tracked frame f: T_fw = T_fk T_kw, so a left perturbation
  // d_k of the keyframe moves it by Ad(T_fk) d_k, and its tracking against the map adds
  // its own error d_t, whose covariance is the inverse of the tracker's Hessian (images and
  // motion prior). The two are taken as independent:
  //   Sigma_f = Ad(T_fk) Sigma_k Ad(T_fk)^T + H_track^-1.
  if (res->quality != PoseQuality::kGood || !newest_kf_cov_valid_ || num_kf_ == 0) return;
  if (res->keyframe) {
    res->covariance = newest_kf_cov_;
    res->has_covariance = true;
    return;
  }
  const Eigen::LLT<Mat6> llt(tk.info);
  if (llt.info() != Eigen::Success) return;  // the images leave a direction free
  const Mat6 Ad = (tk.T_cw * kf_[num_kf_ - 1].T_cw.Inverse()).Adjoint();
  const Mat6 c = Ad * newest_kf_cov_ * Ad.transpose() + llt.solve(Mat6::Identity());
  if (!c.allFinite()) return;
  res->covariance = 0.5 * (c + c.transpose());
  res->has_covariance = true;
}

void SlidingWindowEstimator::UpdateFrameState(std::int64_t t_ns, const SE3& T_wc, bool first,
                                              const FrameTrack& tk) noexcept {
  const bool flagged = tk.degraded || tk.jumped;
  prev_inliers_ = flagged ? 0u : tk.inliers;  // after a degraded frame the map starts over: no collapse test
  prev_near_inliers_ = flagged ? 0u : tk.near_inliers;
  prev_motion_chi2_ = flagged || tk.from_frontend ? 0.0 : tk.motion_chi2;
  good_run_ = first || flagged || tk.from_frontend ? 0u : good_run_ + 1u;
  if (tk.jumped && have_prev_ && last_t_ > prev_t_) {
    // A jump is not a velocity: the next prediction carries the motion from before it.
    prev_T_wc_ = T_wc * (last_T_wc_.Inverse() * prev_T_wc_);
    prev_t_ = t_ns - (last_t_ - prev_t_);
  } else {
    prev_T_wc_ = last_T_wc_;
    prev_t_ = last_t_;
    have_prev_ = have_last_;
  }
  last_T_wc_ = T_wc;
  last_t_ = t_ns;
  have_last_ = true;
}

}  // namespace swba
