// The sliding-window estimator (see sliding_window.hpp and docs/estimator.md).
#include "estimator/window/sliding_window.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace swba {

namespace {
constexpr int kMaxDim = 6 * static_cast<int>(kMaxKeyframes);

SolverCapacity WindowSolverCapacity() {
  SolverCapacity c;
  c.max_poses = kMaxKeyframes;
  c.max_landmarks = kMaxLandmarks;
  c.max_observations = static_cast<std::uint32_t>(SlidingWindowEstimator::kMaxObservations);
  c.max_relative = 2 * kMaxKeyframes;
  return c;
}
}  // namespace

Status WindowConfig::Validate() const noexcept {
  if (max_keyframes < 3 || max_keyframes > kMaxKeyframes) {
    return Status(StatusCode::kOutOfRange, "must be in [3, kMaxKeyframes]", "max_keyframes");
  }
  if (max_landmarks < 16 || max_landmarks > kMaxLandmarks) {
    return Status(StatusCode::kOutOfRange, "must be in [16, kMaxLandmarks]", "max_landmarks");
  }
  if (!(sigma_px > 0.0) || !std::isfinite(sigma_px)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "sigma_px");
  }
  if (!(loss.scale > 0.0) || !std::isfinite(loss.scale)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "loss_scale");
  }
  if (!(chi2_stereo > 0.0) || !(chi2_mono > 0.0)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "chi2_gate");
  }
  if (!(min_tracked_ratio >= 0.0 && min_tracked_ratio <= 1.0)) {
    return Status(StatusCode::kOutOfRange, "must be in [0, 1]", "min_tracked_ratio");
  }
  if (!(min_parallax_px > 0.0)) return Status(StatusCode::kOutOfRange, "must be > 0", "min_parallax_px");
  if (max_frame_gap < 1) return Status(StatusCode::kOutOfRange, "must be >= 1", "max_frame_gap");
  if (min_tracked < 3 || min_tracked > kMaxFeatures) {
    return Status(StatusCode::kOutOfRange, "must be in [3, kMaxFeatures]", "min_tracked");
  }
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0)) {
    return Status(StatusCode::kOutOfRange, "must be in [0, 1]", "min_inlier_fraction");
  }
  if (!(max_motion_chi2 >= 0.0) || !std::isfinite(max_motion_chi2)) {
    return Status(StatusCode::kOutOfRange, "must be >= 0", "max_motion_chi2");
  }
  if (!(min_depth_m > 0.0 && max_depth_m > min_depth_m)) {
    return Status(StatusCode::kOutOfRange, "need 0 < min_depth_m < max_depth_m", "max_depth_m");
  }
  if (!(motion_sigma_t > 0.0) || !(motion_sigma_r > 0.0)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "motion_sigma");
  }
  if (!(tracking_prior_scale > 0.0) || !std::isfinite(tracking_prior_scale)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "tracking_prior_scale");
  }
  if (tracking_iterations < 1 || tracking_iterations > 100) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 100]", "tracking_iterations");
  }
  if (!(carry_max_depth_m > 0.0)) {
    return Status(StatusCode::kOutOfRange, "must be > 0", "carry_max_depth_m");
  }
  if (!(carry_weight > 0.0 && carry_weight <= 1.0)) {
    return Status(StatusCode::kOutOfRange, "must be in (0, 1]", "carry_weight");
  }
  if (!(attach_chi2_scale >= 1.0)) {
    return Status(StatusCode::kOutOfRange, "must be >= 1", "attach_chi2_scale");
  }
  if (window_solver.max_iterations < 1 || window_solver.max_iterations > 100) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 100]", "max_iterations");
  }
  return Status::Ok();
}

std::size_t SlidingWindowEstimator::ArenaBytes() noexcept {
  Arena a = SizingArena();
  BaSolver s;
  (void)s.Init(WindowSolverCapacity(), &a);
  (void)a.Allocate<Vec3>(kMaxLandmarks);
  (void)a.Allocate<Handle>(kMaxLandmarks);
  (void)a.Allocate<CameraPointPrior>(kMaxLandmarks);
  (void)a.Allocate<BaObservation>(kMaxObservations);
  (void)a.Allocate<std::uint32_t>(kMaxLandmarks + 1);
  for (int i = 0; i < 2; ++i) {
    (void)a.Allocate<double>(static_cast<std::size_t>(kMaxDim) * kMaxDim);
    (void)a.Allocate<double>(kMaxDim);
  }
  (void)a.Allocate<TrackingObservation>(kMaxFeatures);
  (void)a.Allocate<Handle>(kMaxFeatures);
  (void)a.Allocate<std::uint32_t>(kMaxFeatures);
  (void)a.Allocate<std::int8_t>(kMaxFeatures);
  return a.BytesNeeded();
}

Status SlidingWindowEstimator::Init(const WindowConfig& config, const StereoPinhole& camera,
                                    Arena* arena) noexcept {
  SWBA_RETURN_IF_ERROR(config.Validate());
  SWBA_RETURN_IF_ERROR(camera.Validate());
  cfg_ = config;
  cam_ = camera;
  SWBA_RETURN_IF_ERROR(solver_.Init(WindowSolverCapacity(), arena));
  prob_landmarks_ = arena->Allocate<Vec3>(kMaxLandmarks);
  prob_handles_ = arena->Allocate<Handle>(kMaxLandmarks);
  prob_point_ = arena->Allocate<CameraPointPrior>(kMaxLandmarks);
  prob_obs_ = arena->Allocate<BaObservation>(kMaxObservations);
  prob_begin_ = arena->Allocate<std::uint32_t>(kMaxLandmarks + 1);
  prior_H_ = arena->Allocate<double>(static_cast<std::size_t>(kMaxDim) * kMaxDim);
  prior_b_ = arena->Allocate<double>(kMaxDim);
  marg_H_ = arena->Allocate<double>(static_cast<std::size_t>(kMaxDim) * kMaxDim);
  marg_b_ = arena->Allocate<double>(kMaxDim);
  track_obs_ = arena->Allocate<TrackingObservation>(kMaxFeatures);
  track_handles_ = arena->Allocate<Handle>(kMaxFeatures);
  frame_valid_ = arena->Allocate<std::uint32_t>(kMaxFeatures);
  attach_ = arena->Allocate<std::int8_t>(kMaxFeatures);
  SWBA_RETURN_IF_ERROR(arena->Check("SlidingWindowEstimator"));
  initialized_ = true;
  Reset(SE3());
  return Status::Ok();
}

void SlidingWindowEstimator::Reset(const SE3& T_wc_first) noexcept {
  pool_.Clear();
  for (MapSlot& s : map_) s = MapSlot{};
  num_kf_ = 0;
  prior_n_ = 0;
  for (std::uint32_t k = 0; k < kMaxKeyframes; ++k) rel_valid_[k] = odo_valid_[k] = false;
  have_odometry_ = false;
  have_last_ = have_prev_ = false;
  frames_since_kf_ = 0;
  prev_inliers_ = 0;
  prev_near_inliers_ = 0;
  prev_motion_chi2_ = 0.0;
  good_run_ = 0;
  first_T_wc_ = T_wc_first;
  newest_kf_cov_valid_ = false;
}

std::uint32_t SlidingWindowEstimator::NonFiniteStateValues() const noexcept {
  std::uint32_t bad = 0;
  auto count = [&bad](const double* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) bad += std::isfinite(v[i]) ? 0u : 1u;
  };
  auto count_pose = [&count](const SE3& T) {
    count(T.rotation().quaternion().coeffs().data(), 4);
    count(T.translation().data(), 3);
  };
  for (std::uint32_t k = 0; k < num_kf_; ++k) count_pose(kf_[k].T_cw);
  count_pose(last_T_wc_);
  count_pose(prev_T_wc_);
  for (std::size_t i = 0; i < kMaxLandmarks; ++i) {
    const Landmark* lm = pool_.Get(pool_.HandleAt(i));
    if (lm != nullptr) count(lm->X.data(), 3);
  }
  const std::size_t m = 6u * prior_n_;
  if (m > 0) {
    count(prior_H_, m * m);
    count(prior_b_, m);
  }
  return bad;
}

// A change of world frame, X_new = G X_old. With T_cw and left perturbations in the camera
// frame (dx = Log(T T0^-1)), every cost term is invariant when the poses, the prior's FEJ
// points and the motion model move with the world: T_cw <- T_cw G^-1, T0 <- T0 G^-1,
// T_wc <- G T_wc, X <- G X. The prior's H and b, the motion and odometry factors (relative
// poses) and the carried point priors (camera frame) stay as they are (docs/estimator.md,
// "Re-anchoring the window").
Status SlidingWindowEstimator::Reanchor(const SE3& G_new_old) noexcept {
  const Mat4 m = G_new_old.Matrix();
  if (!m.allFinite()) return Status(StatusCode::kInvalidArgument, "non-finite transform", "G_new_old");
  const Mat3 R = m.block<3, 3>(0, 0);
  if (!((R.transpose() * R - Mat3::Identity()).norm() < 1e-9 && R.determinant() > 0.0)) {
    return Status(StatusCode::kInvalidArgument, "rotation is not orthonormal", "G_new_old");
  }
  const SE3 G_inv = G_new_old.Inverse();
  for (std::uint32_t k = 0; k < num_kf_; ++k) kf_[k].T_cw = kf_[k].T_cw * G_inv;
  for (std::uint32_t k = 0; k < prior_n_; ++k) prior_T0_[k] = prior_T0_[k] * G_inv;
  pool_.ForEach([&](Handle, Landmark& lm) { lm.X = G_new_old * lm.X; });
  last_T_wc_ = G_new_old * last_T_wc_;
  prev_T_wc_ = G_new_old * prev_T_wc_;
  first_T_wc_ = G_new_old * first_T_wc_;
  ++health_.reanchors;
  return Status::Ok();
}

// ---- track id map ------------------------------------------------------------------

// Linear probing without tombstones: an erase moves later entries of the probe chain back
// into the hole (backward-shift deletion), so the table never fills with deleted slots and a
// lookup of an absent id ends at the first free slot.
namespace {
std::uint32_t MapHome(std::uint32_t key, std::uint32_t slots) noexcept { return (key * 2654435761u) % slots; }
}  // namespace

SlidingWindowEstimator::Handle SlidingWindowEstimator::MapFind(std::uint32_t key) const noexcept {
  std::uint32_t i = MapHome(key, kMapSlots);
  for (std::uint32_t probe = 0; probe < kMapSlots; ++probe, i = (i + 1) % kMapSlots) {
    if (map_[i].state == 0) return Handle{};
    if (map_[i].key == key) return map_[i].value;
  }
  return Handle{};
}
void SlidingWindowEstimator::MapInsert(std::uint32_t key, Handle h) noexcept {
  std::uint32_t i = MapHome(key, kMapSlots);
  for (std::uint32_t probe = 0; probe < kMapSlots; ++probe, i = (i + 1) % kMapSlots) {
    if (map_[i].state == 0) {
      map_[i] = MapSlot{key, h, 1};
      return;
    }
  }
  SWBA_ASSERT_MSG(false, "track map full: it has twice the landmark capacity");
}
void SlidingWindowEstimator::MapErase(std::uint32_t key) noexcept {
  std::uint32_t hole = MapHome(key, kMapSlots);
  std::uint32_t probe = 0;
  for (; probe < kMapSlots; ++probe, hole = (hole + 1) % kMapSlots) {
    if (map_[hole].state == 0) return;  // not in the map
    if (map_[hole].key == key) break;
  }
  if (probe == kMapSlots) return;
  // Walk the rest of the chain; an entry whose home is not cyclically in (hole, j] would no
  // longer be found past the hole, so it moves into it and its slot becomes the hole.
  for (std::uint32_t j = (hole + 1) % kMapSlots; map_[j].state != 0; j = (j + 1) % kMapSlots) {
    const std::uint32_t home = MapHome(map_[j].key, kMapSlots);
    const bool stays = hole <= j ? (hole < home && home <= j) : (hole < home || home <= j);
    if (stays) continue;
    map_[hole] = map_[j];
    hole = j;
  }
  map_[hole] = MapSlot{};
}

std::uint32_t SlidingWindowEstimator::track_map_free_slots() const noexcept {
  std::uint32_t n = 0;
  for (const MapSlot& slot : map_) n += slot.state == 0 ? 1u : 0u;
  return n;
}

// ---- helpers -----------------------------------------------------------------------

int SlidingWindowEstimator::KeyframeIndex(std::uint32_t kf_id) const noexcept {
  for (std::uint32_t k = 0; k < num_kf_; ++k) {
    if (kf_[k].id == kf_id) return static_cast<int>(k);
  }
  return -1;
}

bool SlidingWindowEstimator::HaveVelocity() const noexcept {
  return have_last_ && have_prev_ && last_t_ > prev_t_;
}

SE3 SlidingWindowEstimator::PredictPose(std::int64_t t_ns) const noexcept {
  if (!have_last_) return first_T_wc_;
  if (!HaveVelocity()) return last_T_wc_;
  // Constant velocity in the camera frame: T_wc(t) = T_last Exp(xi * dt / dt_prev).
  const double dt_prev = static_cast<double>(last_t_ - prev_t_) * 1e-9;
  const double dt = static_cast<double>(t_ns - last_t_) * 1e-9;
  const Vec6 xi = (prev_T_wc_.Inverse() * last_T_wc_).Log();
  const double s = std::fmin(std::fmax(dt / dt_prev, 0.0), 10.0);
  return last_T_wc_ * SE3::Exp(s * xi);
}

Mat6 SlidingWindowEstimator::PriorSqrtInfo(double dt_s) const noexcept {
  const double dt = std::fmax(dt_s, 1e-3);
  return SqrtInfoFromSigmas(cfg_.motion_sigma_t * dt, cfg_.motion_sigma_r * dt);
}

void SlidingWindowEstimator::RemoveLandmark(Handle h) noexcept {
  const Landmark* lm = pool_.Get(h);
  if (lm == nullptr) return;
  MapErase(lm->track_id);
  (void)pool_.Release(h);
}

SlidingWindowEstimator::Handle SlidingWindowEstimator::AllocateLandmark(
    std::uint64_t frame_index) noexcept {
  if (pool_.size() >= cfg_.max_landmarks) {
    // Eviction score: fewest observations first, then the longest unseen; never one this
    // keyframe sees (then the new landmark is refused). Slot order breaks ties (deterministic).
    Handle victim{};
    std::size_t best_obs = ~std::size_t{0};
    std::uint64_t best_seen = ~std::uint64_t{0};
    pool_.ForEach([&](Handle h, Landmark& lm) {
      if (lm.last_seen_frame == frame_index) return;
      if (lm.obs.size() < best_obs || (lm.obs.size() == best_obs && lm.last_seen_frame < best_seen)) {
        victim = h;
        best_obs = lm.obs.size();
        best_seen = lm.last_seen_frame;
      }
    });
    if (!victim.valid()) return Handle{};
    RemoveLandmark(victim);
    ++health_.landmarks_evicted;
  }
  return pool_.Allocate();
}

void SlidingWindowEstimator::AddOdometry(const SE3& T_prev_next, const Mat6& sqrt_info) noexcept {
  pending_odometry_.T_ab = T_prev_next.Inverse();  // factor measures T_{c_a c_b}
  pending_odometry_.sqrt_info = sqrt_info;
  have_odometry_ = true;
}

void SlidingWindowEstimator::BuildProblem() noexcept {
  for (std::uint32_t k = 0; k < num_kf_; ++k) {
    prob_poses_[k] = kf_[k].T_cw;
    prob_fixed_[k] = 0;
  }
  // Gauge: the oldest keyframe is held constant in both modes. In marginalize mode the prior
  // then carries the relative information the leaving keyframes had. Its absolute part is
  // consistent (docs/estimator.md, "Consistency of the prior"), but a window gauged by the
  // prior alone measured worse on the corridor (1.53x batch against 1.20x): the prior is
  // weak where the leaving keyframe's views were dropped, and the oldest keyframe's
  // estimate, made while it had them all, holds that information back.
  prob_fixed_[0] = 1;
  std::uint32_t nl = 0, no = 0;
  pool_.ForEach([&](Handle h, Landmark& lm) {
    if (lm.obs.empty()) return;
    prob_begin_[nl] = no;
    for (const LandmarkObs& o : lm.obs) {
      const int i = KeyframeIndex(o.kf_id);
      if (i < 0) continue;
      BaObservation& b = prob_obs_[no++];
      b.pose = static_cast<std::uint32_t>(i);
      b.landmark = nl;
      b.z = o.z;
      b.stereo = o.stereo;
      b.active = true;
    }
    prob_landmarks_[nl] = lm.X;
    prob_handles_[nl] = h;
    CameraPointPrior& cp = prob_point_[nl];
    cp = lm.carried;
    if (cp.active) {
      // It acts through the carrying keyframe's observation: gone with it (an outlier).
      bool held = false;
      for (const LandmarkObs& o : lm.obs) held = held || o.kf_id == lm.carried.pose;
      const int i = KeyframeIndex(lm.carried.pose);
      if (!held || i < 0) {
        lm.carried.active = cp.active = false;
        ++health_.carried_lost;
      } else {
        cp.pose = static_cast<std::uint32_t>(i);
      }
    }
    ++nl;
  });
  prob_begin_[nl] = no;
  std::uint32_t nr = 0;
  for (std::uint32_t k = 1; k < num_kf_; ++k) {
    if (rel_valid_[k]) {
      prob_rel_[nr] = rel_[k];
      prob_rel_[nr].a = k - 1;
      prob_rel_[nr].b = k;
      ++nr;
    }
    if (odo_valid_[k]) {
      prob_rel_[nr] = odo_[k];
      prob_rel_[nr].a = k - 1;
      prob_rel_[nr].b = k;
      ++nr;
    }
  }
  problem_ = BaProblem{};
  problem_.poses = prob_poses_;
  problem_.pose_fixed = prob_fixed_;
  problem_.num_poses = num_kf_;
  problem_.landmarks = prob_landmarks_;
  problem_.num_landmarks = nl;
  problem_.observations = prob_obs_;
  problem_.num_observations = no;
  problem_.landmark_begin = prob_begin_;
  problem_.relative = prob_rel_;
  problem_.num_relative = nr;
  problem_.camera = cam_;
  problem_.sigma_px = cfg_.sigma_px;
  problem_.loss = cfg_.loss;
  problem_.point_prior = prob_point_;
  if (cfg_.mode == WindowMode::kMarginalize && prior_n_ > 0) {
    problem_.prior.num_poses = prior_n_;
    problem_.prior.pose_index = prior_index_;
    problem_.prior.linearization_point = prior_T0_;
    problem_.prior.H = prior_H_;
    problem_.prior.b = prior_b_;
  }
}

Termination SlidingWindowEstimator::SolveWindow(NowFn now, void* ctx,
                                                std::int64_t deadline_ns) noexcept {
  BuildProblem();
  SolverOptions o = cfg_.window_solver;
  o.now = now;
  o.now_ctx = ctx;
  o.deadline_ns = deadline_ns;
  const SolverSummary s = solver_.Solve(&problem_, o);
  switch (s.termination) {
    case Termination::kConverged: ++health_.solver_converged; break;
    case Termination::kIterationCap: ++health_.solver_iteration_cap; break;
    case Termination::kDeadline: ++health_.solver_deadline; break;
    default: ++health_.solver_failures; break;
  }
  // The solver only ever writes accepted (finite) states: copy them back.
  for (std::uint32_t k = 0; k < num_kf_; ++k) kf_[k].T_cw = prob_poses_[k];
  for (std::uint32_t j = 0; j < problem_.num_landmarks; ++j) {
    Landmark* lm = pool_.Get(prob_handles_[j]);
    if (lm != nullptr) lm->X = prob_landmarks_[j];
  }
  return s.termination;
}

void SlidingWindowEstimator::RemoveOutliers() noexcept {
  pool_.ForEach([&](Handle h, Landmark& lm) {
    const std::size_t removed = lm.obs.erase_if_not([&](const LandmarkObs& o) {
      const int i = KeyframeIndex(o.kf_id);
      if (i < 0) return false;
      double chi2 = 0.0;
      if (!ReprojectionChi2(cam_, kf_[i].T_cw, lm.X, o.z, o.stereo, cfg_.sigma_px, &chi2)) {
        return false;
      }
      return chi2 <= (o.stereo ? cfg_.chi2_stereo : cfg_.chi2_mono);
    });
    health_.outliers_removed += removed;
    if (lm.obs.empty()) {
      RemoveLandmark(h);
      ++health_.landmarks_dropped;
    }
  });
}

void SlidingWindowEstimator::InsertKeyframe(const FrameObservations& f, const SE3& T_cw,
                                            std::uint32_t n_valid, bool prediction_refuted) noexcept {
  Keyframe& kf = kf_[num_kf_];
  kf.T_cw = T_cw;
  kf.t_ns = f.timestamp_ns;
  kf.frame_index = f.frame_index;
  kf.id = next_kf_id_++;
  rel_valid_[num_kf_] = odo_valid_[num_kf_] = false;
  if (num_kf_ > 0) {
    // Motion model: the relative motion the constant-velocity prediction expected.
    const Keyframe& prev = kf_[num_kf_ - 1];
    const SE3 T_pred_cw = PredictPose(f.timestamp_ns).Inverse();
    RelativePoseFactor& r = rel_[num_kf_];
    r.T_ab = prev.T_cw * T_pred_cw.Inverse();
    r.sqrt_info = PriorSqrtInfo(static_cast<double>(f.timestamp_ns - prev.t_ns) * 1e-9);
    r.active = true;
    // Only a prediction from a velocity is a motion model: the one frame after a start
    // (or a reset) is predicted at the last pose, and a zero-motion factor would pull a
    // vehicle that started at speed back towards it. Nor is a prediction the images refuted
    // (the frame was tracked from the front-end's motion: a reversal or a stop at speed):
    // a factor centred on it would pull the keyframe metres back towards a motion that did
    // not happen (a KITTI reversal at 6 m per frame: the step held to 0.57 of its length).
    rel_valid_[num_kf_] = HaveVelocity() && !prediction_refuted;
    if (have_odometry_) {
      odo_[num_kf_] = pending_odometry_;
      odo_valid_[num_kf_] = true;
      have_odometry_ = false;
    }
  }
  ++num_kf_;
  ++health_.keyframes;
  const SE3 T_wc = T_cw.Inverse();
  // Every landmark this keyframe sees is marked first, so that making room for a new one
  // below never evicts one whose observation comes later in the list.
  for (std::uint32_t v = 0; v < n_valid; ++v) {
    Landmark* lm = attach_[v] == kNotAttached ? nullptr : pool_.Get(track_handles_[v]);
    if (lm != nullptr) lm->last_seen_frame = f.frame_index;
  }
  std::uint32_t attached = 0;
  for (std::uint32_t v = 0; v < n_valid; ++v) {
    const StereoObservation& o = f.observations[frame_valid_[v] & 0x7fffffffu];
    const bool stereo = (frame_valid_[v] & 0x80000000u) == 0 && o.stereo();
    const Vec3 z(o.u_left, o.v_left, stereo ? o.u_right : 0.0);
    if (attach_[v] == kNotAttached) continue;  // a tracking outlier: not attached, not re-created
    // The handle may have gone stale since tracking: marginalizing or dropping the oldest
    // keyframe removes landmarks. Then the track starts a new landmark below.
    Handle h = track_handles_[v];
    if (pool_.Get(h) != nullptr) {
      Landmark* lm = pool_.Get(h);
      LandmarkObs* lo = lm->obs.emplace_back();
      if (lo != nullptr) {  // at most one observation per keyframe: never full here
        lo->kf_id = kf.id;
        lo->z = z;
        lo->stereo = stereo;
        lm->last_seen_frame = f.frame_index;
        ++attached;
        health_.tracking_outliers_attached += attach_[v] == kAttachBeyondGate ? 1u : 0u;
      }
      continue;
    }
    Vec3 p_c;
    if (!stereo || !cam_.Triangulate(z, &p_c).ok() || p_c.z() < cfg_.min_depth_m ||
        p_c.z() > cfg_.max_depth_m) {
      ++health_.landmarks_not_triangulated;
      continue;
    }
    h = AllocateLandmark(f.frame_index);
    Landmark* lm = pool_.Get(h);
    if (lm == nullptr) {
      ++health_.landmarks_refused;
      continue;
    }
    lm->track_id = o.track_id;
    lm->X = T_wc * p_c;
    lm->last_seen_frame = f.frame_index;
    LandmarkObs* lo = lm->obs.emplace_back();
    if (lo == nullptr) continue;  // cannot happen: a new landmark has room
    lo->kf_id = kf.id;
    lo->z = z;
    lo->stereo = true;
    MapInsert(o.track_id, h);
    ++health_.landmarks_created;
    ++attached;
  }
  kf.observations_at_insert = attached;
}

}  // namespace swba
