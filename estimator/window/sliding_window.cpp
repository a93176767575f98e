// The sliding-window estimator (see sliding_window.hpp and docs/estimator.md).
#include "estimator/window/sliding_window.hpp"

#include "estimator/ba/marginalization.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace swba {

namespace {
constexpr int kMaxDim = 6 * static_cast<int>(kMaxKeyframes);
// A frame is tracked again from the front-end's motion only when that motion agrees with
// the prediction's rotation within this [rad] (ProcessFrame, "front-end motion").
constexpr double kFrontendMotionMaxRotation = 0.05;
using Mat63 = Eigen::Matrix<double, 6, 3>;

// A reprojection residual r = (uvu - z) / sigma, whitened in place: its right column zeroed
// for a mono view, and the square root of its robust weight returned, by which the caller
// scales r and the Jacobians (already divided by sigma): the solver's IRLS linearization.
double WhitenRobust(const RobustLoss& loss, bool stereo, Vec3* r) noexcept {
  if (!stereo) (*r)(2) = 0.0;
  double w = 1.0;
  loss.Evaluate(r->squaredNorm(), &w);
  return std::sqrt(w);
}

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

// ---- window maintenance ------------------------------------------------------------

namespace {
template <typename T>
void ShiftLeft(T* a, bool* valid, std::uint32_t n) {
  for (std::uint32_t k = 0; k + 1 < n; ++k) {
    a[k] = a[k + 1];
    valid[k] = valid[k + 1];
  }
  valid[0] = false;  // the factor into the new oldest keyframe has no predecessor
}
}  // namespace

void SlidingWindowEstimator::DropOldestKeyframe() noexcept {
  const std::uint32_t id = kf_[0].id;
  pool_.ForEach([&](Handle h, Landmark& lm) {
    lm.obs.erase_if_not([&](const LandmarkObs& o) { return o.kf_id != id; });
    if (lm.obs.empty()) {
      RemoveLandmark(h);
      ++health_.landmarks_dropped;
    }
  });
  for (std::uint32_t k = 0; k + 1 < num_kf_; ++k) kf_[k] = kf_[k + 1];
  ShiftLeft(rel_, rel_valid_, num_kf_);
  ShiftLeft(odo_, odo_valid_, num_kf_);
  --num_kf_;
  ++health_.keyframes_dropped;
}

void SlidingWindowEstimator::MarginalizeOldestKeyframe() noexcept {
  // Fold keyframe 0, every landmark it observes (all of their observations) and the
  // motion factor 0 -> 1 into a dense Gaussian prior on keyframes 1..K-1 (docs/estimator.md);
  // a landmark the newest keyframe still sees stays, keyframe 0's observation of it being
  // carried to a keyframe still in the window (or dropped) instead:
  //   1. linearize those factors with Jacobians at the first estimates x0 (FEJ: a pose
  //      already in the prior keeps its T0; the others enter at their current value) and
  //      residuals at the current state moved to x0 by the same Jacobians;
  //   2. eliminate each landmark's 3x3 block (Schur), as the solver does;
  //   3. add the old prior; eliminate keyframe 0's 6x6 block (pseudo-inverse);
  //   4. symmetrize, and clamp negative eigenvalues so the prior stays PSD.
  const std::uint32_t K = num_kf_;
  const int n = 6 * static_cast<int>(K);
  Eigen::Map<Eigen::MatrixXd> H(marg_H_, n, n);
  Eigen::Map<Eigen::VectorXd> b(marg_b_, n);
  H.setZero();
  b.setZero();
  SE3 lin[kMaxKeyframes];
  for (std::uint32_t k = 0; k < K; ++k) lin[k] = kf_[k].T_cw;
  for (std::uint32_t k = 0; k < prior_n_; ++k) lin[prior_index_[k]] = prior_T0_[k];
  Vec6 dx_c[kMaxKeyframes];  // current state relative to the first estimate
  for (std::uint32_t k = 0; k < K; ++k) dx_c[k] = (kf_[k].T_cw * lin[k].Inverse()).Log();
  const bool k0_fixed = prior_n_ == 0;  // the gauge keyframe: a constant, not a variable
  const std::uint32_t id0 = kf_[0].id;
  const double inv_sigma = 1.0 / cfg_.sigma_px;
  const bool keep_tracked = cfg_.keep_tracked_landmarks;
  const bool carry = cfg_.carry_observations;

  pool_.ForEach([&](Handle h, Landmark& lm) {
    bool seen_by_0 = false, seen_by_newest = false;
    for (const LandmarkObs& o : lm.obs) {
      seen_by_0 = seen_by_0 || o.kf_id == id0;
      seen_by_newest = seen_by_newest || o.kf_id == kf_[K - 1].id;
    }
    if (!seen_by_0) return;
    if (keep_tracked && seen_by_newest && lm.obs.size() > 1) {
      // Still tracked: keep the landmark (and its refined position). The leaving keyframe's
      // observation of it is carried to the oldest keyframe that still sees it (default,
      // CarryObservation), or dropped. Dropping it loses the information that ties a long
      // track to the keyframes that left (docs/estimator.md, "Carried observations").
      if (carry) CarryObservation(&lm);
      lm.obs.erase_if_not([&](const LandmarkObs& o) { return o.kf_id != id0; });
      ++health_.observations_dropped;
      return;
    }
    Mat3 V = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    Mat63 W[kMaxKeyframes];
    int idx[kMaxKeyframes];
    int m = 0;
    for (const LandmarkObs& o : lm.obs) {
      const int i = KeyframeIndex(o.kf_id);
      if (i < 0) continue;
      // Jacobians at the first estimate, residual at the current state, re-expressed
      // around the first estimate: r0 = r(x_c) - J (x_c - x0) (see the header comment).
      Vec3 uvu, uvu_c;
      Mat36 Jp;
      Mat3 Jx;
      if (!cam_.ProjectWorld(lin[i], lm.X, &uvu, &Jp, &Jx).ok()) continue;
      if (!cam_.Project(kf_[i].T_cw * lm.X, &uvu_c).ok()) continue;
      Vec3 r = (uvu_c - o.z - Jp * dx_c[i]) * inv_sigma;
      const double s = WhitenRobust(cfg_.loss, o.stereo, &r);
      if (!o.stereo) {
        Jp.row(2).setZero();
        Jx.row(2).setZero();
      }
      Jp *= s * inv_sigma;
      Jx *= s * inv_sigma;
      r *= s;
      V.noalias() += Jx.transpose() * Jx;
      g.noalias() += Jx.transpose() * r;
      // Carried observations on this keyframe (a quadratic in its camera-frame point
      // p = T X): Jacobians [I, -hat(p)] and R at the first estimate, gradient moved there.
      const bool carried = lm.carried.active && lm.carried.pose == o.kf_id;
      Mat6 Hc = Mat6::Zero();
      Vec6 bc = Vec6::Zero();
      Mat63 Wc = Mat63::Zero();
      if (carried) {
        const Vec3 pl = lin[i] * lm.X;
        const Mat3 Rl = lin[i].rotation().Matrix();
        Mat36 Jc;
        Jc.leftCols<3>().setIdentity();
        Jc.rightCols<3>() = -Hat(pl);
        const Vec3 g0 = lm.carried.Gradient(kf_[i].T_cw * lm.X) - lm.carried.H * (Jc * dx_c[i]);
        V.noalias() += Rl.transpose() * lm.carried.H * Rl;
        g.noalias() += Rl.transpose() * g0;
        Hc.noalias() = Jc.transpose() * lm.carried.H * Jc;
        bc.noalias() = Jc.transpose() * g0;
        Wc.noalias() = Jc.transpose() * lm.carried.H * Rl;
      }
      if (i == 0 && k0_fixed) continue;
      H.block<6, 6>(6 * i, 6 * i).noalias() += Jp.transpose() * Jp + Hc;
      b.segment<6>(6 * i).noalias() += Jp.transpose() * r + bc;
      W[m].noalias() = Jp.transpose() * Jx + Wc;
      idx[m++] = i;
    }
    // Its 3x3 block by the pseudo-inverse: a point seen once by a mono view (rank 2) must
    // take back the pose information along its ray, not leave it as if it were known.
    const double* Wp[kMaxKeyframes];
    for (int a = 0; a < m; ++a) Wp[a] = W[a].data();
    (void)EliminatePoint(V.data(), g.data(), Wp, idx, m, n, H.data(), b.data());
    RemoveLandmark(h);
    ++health_.landmarks_marginalized;
  });
  const RelativePoseFactor* factors[2] = {rel_valid_[1] ? &rel_[1] : nullptr,
                                          odo_valid_[1] ? &odo_[1] : nullptr};
  for (const RelativePoseFactor* f : factors) {
    if (f == nullptr || K < 2) continue;
    Mat6 Ja, Jb;
    (void)f->Evaluate(lin[0], lin[1], &Ja, &Jb);
    const Vec6 r = f->Evaluate(kf_[0].T_cw, kf_[1].T_cw) - Ja * dx_c[0] - Jb * dx_c[1];
    H.block<6, 6>(6, 6).noalias() += Jb.transpose() * Jb;
    b.segment<6>(6).noalias() += Jb.transpose() * r;
    if (!k0_fixed) {
      H.block<6, 6>(0, 0).noalias() += Ja.transpose() * Ja;
      H.block<6, 6>(0, 6).noalias() += Ja.transpose() * Jb;
      H.block<6, 6>(6, 0).noalias() += Jb.transpose() * Ja;
      b.segment<6>(0).noalias() += Ja.transpose() * r;
    }
  }
  if (prior_n_ > 0) {
    const int m = 6 * static_cast<int>(prior_n_);
    Eigen::Map<const Eigen::MatrixXd> Hp(prior_H_, m, m);
    Eigen::Map<const Eigen::VectorXd> bp(prior_b_, m);
    for (std::uint32_t k = 0; k < prior_n_; ++k) {
      const int ik = 6 * static_cast<int>(prior_index_[k]);
      b.segment<6>(ik) += bp.segment<6>(6 * static_cast<int>(k));  // dx = 0 at the FEJ points
      for (std::uint32_t l = 0; l < prior_n_; ++l) {
        H.block<6, 6>(ik, 6 * static_cast<int>(prior_index_[l])) += Hp.block<6, 6>(6 * static_cast<int>(k), 6 * static_cast<int>(l));
      }
    }
  }
  // Keyframe 0 is the leading 6x6 block. As the gauge constant its block is zero, and the
  // pseudo-inverse then removes nothing.
  const MarginalizeResult mr = MarginalizeLeading(marg_H_, marg_b_, n, 6, prior_H_, prior_b_);
  if (mr.psd_repaired) ++health_.prior_psd_repairs;
  prior_n_ = K - 1;
  for (std::uint32_t k = 0; k < prior_n_; ++k) {
    prior_index_[k] = k;  // window indices after the shift below
    prior_T0_[k] = lin[k + 1];
  }
  for (std::uint32_t k = 0; k + 1 < num_kf_; ++k) kf_[k] = kf_[k + 1];
  ShiftLeft(rel_, rel_valid_, num_kf_);
  ShiftLeft(odo_, odo_valid_, num_kf_);
  --num_kf_;
  ++health_.marginalizations;
}

void SlidingWindowEstimator::CarryObservation(Landmark* lm) noexcept {
  // Keyframe 0 leaves and the landmark stays: its observation z0 (with what keyframe 0 was
  // already carrying for this landmark) is a quadratic in p0 = T_0 X, linearized at the
  // current estimate: 0.5 |r + J (p0 - p0^)|^2, J the whitened, IRLS-weighted projection
  // Jacobian. Keyframe a, the oldest other keyframe that sees the landmark, has
  // p0 = T_0 T_a^-1 p_a, so with R_0a = R_0 R_a^T the same quadratic in p_a is
  //   H_a = R_0a^T H_0 R_0a,  b_a = R_0a^T b_0,  around p_a^ = T_a X.
  // The relative pose T_0a is taken at its current estimate, as exact: the approximation.
  // It is sub-millimetre between neighbouring keyframes, against the centimetres one pixel
  // is at the landmark's depth; nothing is conditioned on an absolute pose.
  const std::uint32_t id0 = kf_[0].id;
  const LandmarkObs* o0 = nullptr;
  int a = -1;
  for (const LandmarkObs& o : lm->obs) {
    if (o.kf_id == id0) {
      o0 = &o;
      continue;
    }
    const int i = KeyframeIndex(o.kf_id);
    if (i > 0 && (a < 0 || i < a)) a = i;
  }
  if (o0 == nullptr || a < 0) return;
  const SE3& T0 = kf_[0].T_cw;
  const Vec3 p0 = T0 * lm->X;
  // Far points are dropped as before: on KITTI (points to 120 m) carrying their views made
  // the drift worse, limiting carry to 30 m kept it (docs/estimator.md).
  if (!(p0.z() <= cfg_.carry_max_depth_m)) {
    if (lm->carried.active) ++health_.carried_lost;
    lm->carried.active = false;
    return;
  }
  Vec3 uvu;
  Mat3 J;
  if (!cam_.Project(p0, &uvu, &J).ok()) {
    if (lm->carried.active) ++health_.carried_lost;
    lm->carried.active = false;
    return;
  }
  const double inv_sigma = 1.0 / cfg_.sigma_px;
  Vec3 r = (uvu - o0->z) * inv_sigma;
  const double s = WhitenRobust(cfg_.loss, o0->stereo, &r);
  if (!o0->stereo) J.row(2).setZero();
  J *= s * inv_sigma;
  r *= s;
  Mat3 H0 = J.transpose() * J;
  Vec3 b0 = J.transpose() * r;
  if (lm->carried.active && lm->carried.pose == id0) {
    H0 += lm->carried.H;
    b0 += lm->carried.Gradient(p0);
  }
  // carry_weight < 1 forgets: what is carried is scaled at every move (a view carried k
  // times keeps w^k of its information), bounding the pull of old views of a feature whose
  // track slid since (LK tracks do, by sub-pixels). It only removes information: the
  // approximation stays conservative.
  H0 *= cfg_.carry_weight;
  b0 *= cfg_.carry_weight;
  const SE3& Ta = kf_[a].T_cw;
  const Mat3 R0a = T0.rotation().Matrix() * Ta.rotation().Matrix().transpose();
  lm->carried.H = R0a.transpose() * H0 * R0a;
  lm->carried.b = R0a.transpose() * b0;
  lm->carried.p0 = Ta * lm->X;
  lm->carried.pose = kf_[a].id;
  lm->carried.active = true;
  ++health_.observations_carried;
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
                                            std::uint32_t n_valid) noexcept {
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
    // vehicle that started at speed back towards it.
    rel_valid_[num_kf_] = HaveVelocity();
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

// ---- the frame ---------------------------------------------------------------------

// The tracked pose's innovation against the prediction, normalised by its covariance:
// e = Log(T_cw T_pred^-1) is the difference of two estimates, the prediction (information
// H_p = L^T L) and what the images alone say (H_o), so Cov(e) = H_p^-1 + H_o^-1 and
//   chi2 = e^T (H_p^-1 + H_o^-1)^-1 e,   (H_p^-1 + H_o^-1)^-1 = H_p - H_p (H_p + H_o)^-1 H_p
// (no inverse of H_o, which is singular when the images leave a direction free). Along a
// direction the images do not pin the solve stays at the prediction and adds nothing;
// along one they pin it is the prior's chi-square.
namespace {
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
  // 1. Validate. frame_valid_ holds the index of each accepted observation; its top bit
  //    marks one demoted to mono. A frame cannot hold more observations than the per-frame
  //    scratch (kMaxFeatures): FrameObservations refuses the excess at its producer.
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

  const SE3 T_pred_wc = PredictPose(f.timestamp_ns);
  SE3 T_cw = T_pred_wc.Inverse();
  // 2. Track against the window's landmarks.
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
  const bool first = num_kf_ == 0;
  std::uint32_t inliers = 0, near_inliers = 0;
  bool degraded = false;
  bool jumped = false;  // the motion gate: the pose is kept, the frame flagged
  bool from_frontend = false;  // tracked from the front-end's motion: the gate starts over
  if (!first) {
    const double dt = have_last_ ? static_cast<double>(f.timestamp_ns - last_t_) * 1e-9 : 0.05;
    PoseTrackerOptions po;
    po.max_iterations = cfg_.tracking_iterations;
    po.sigma_px = cfg_.sigma_px;
    po.loss = cfg_.loss;
    po.chi2_stereo = cfg_.chi2_stereo;
    po.chi2_mono = cfg_.chi2_mono;
    // The first frame after a start or a reset has no velocity to predict from: its
    // "prediction" is the last pose, and a prior there assumes standing still. At 3.6 m per
    // frame that prior (0.15 m at 0.3 s) held the first step of KITTI to 0.66 of its length
    // and the constant-velocity model carried the error on. So that frame is tracked from
    // the last pose without a prior (the images alone; the motion gate needs two good
    // frames anyway), and its pose gives the velocity the next prediction starts from.
    const Mat6 L_pred =
        HaveVelocity() ? PriorSqrtInfo(dt * cfg_.tracking_prior_scale) : Mat6::Zero();
    const PoseTrackerResult tr = TrackPose(cam_, track_obs_, n_track, T_cw, L_pred, po, &T_cw);
    inliers = tr.inliers;
    res.motion_chi2 = InnovationChi2((T_cw * T_pred_wc).Log(), L_pred, tr.info_obs);
    health_.tracking_outliers += n_track - inliers;
    // The inliers nearer than max_depth_m: the ones that fix the position. A point the
    // window solve moved out to hundreds of metres (a far facade matched at a 1 px disparity
    // floor does) fits any translation, so it tracks on through a jump.
    for (std::uint32_t k = 0; k < n_track; ++k) {
      near_inliers += track_obs_[k].inlier && (T_cw * track_obs_[k].X).z() < cfg_.max_depth_m ? 1u : 0u;
    }
    // Degraded: too few inliers, or a collapse of the tracked landmarks to a small inlier
    // fraction (a kidnapping into a similar-looking place leaves a few chance inliers of a
    // wrong motion among many tracks that no longer fit), of all of them or of the near
    // ones (a jump in a pool full of points at infinity keeps those).
    const double frac = cfg_.min_inlier_fraction;
    auto too_few = [&](std::uint32_t all, std::uint32_t near) {
      return all < cfg_.min_tracked ||
             static_cast<double>(all) < frac * static_cast<double>(prev_inliers_) ||
             static_cast<double>(near) < frac * static_cast<double>(prev_near_inliers_);
    };
    // The motion gate: enough inliers, but the pose jumped where no motion the prior allows
    // could take it (below).
    auto gated = [&](double chi2) {
      return cfg_.max_motion_chi2 > 0.0 && good_run_ >= 2 &&
             (chi2 > cfg_.max_motion_chi2 ||
              (good_run_ >= 3 && chi2 + prev_motion_chi2_ > cfg_.max_motion_chi2));
    };
    degraded = too_few(inliers, near_inliers);
    bool gate = !degraded && gated(res.motion_chi2);
    // The prediction may be what failed (a reversal or a stop at speed: the prediction is
    // metres off, and the tracker converges to a few chance inliers or to the right pose
    // that the gate then flags): the front-end measured this frame's motion from its own
    // tracks. Tracked again from there, without the prior that contradicts it; kept when
    // that tracks. Only for a surprise in translation: the rotation of the prediction is
    // what a kidnapping breaks (the soak's land 0.2-0.4 rad off it, a reversal on KITTI at
    // 3-8 mrad), and where the images may fit a wrong pose the gate stays the judge.
    SE3 T_alt = SE3(SO3::FromMatrix(f.motion_R), f.motion_t) * last_T_wc_.Inverse();
    if ((degraded || gate) && f.motion_valid && have_last_ && f.motion_from_ns == last_t_ &&
        (T_alt * T_pred_wc).Log().tail<3>().norm() < kFrontendMotionMaxRotation) {
      const PoseTrackerResult ta =
          TrackPose(cam_, track_obs_, n_track, T_alt, Mat6::Zero(), po, &T_alt);
      std::uint32_t near_alt = 0;
      for (std::uint32_t k = 0; k < n_track; ++k) {
        near_alt += track_obs_[k].inlier && (T_alt * track_obs_[k].X).z() < cfg_.max_depth_m ? 1u : 0u;
      }
      if (!too_few(ta.inliers, near_alt) && ta.inliers >= inliers) {
        health_.tracking_outliers -= n_track - inliers;
        health_.tracking_outliers += n_track - ta.inliers;
        T_cw = T_alt;
        inliers = ta.inliers;
        near_inliers = near_alt;
        res.motion_chi2 = InnovationChi2((T_cw * T_pred_wc).Log(), L_pred, ta.info_obs);
        degraded = false;
        gate = false;
        from_frontend = true;
        ++health_.frontend_motion_frames;
      }
      // Else the degraded path below decides the inlier flags again, at the prediction.
    }
    if (degraded) {
      // Too few inliers: the solved pose is not trusted, the prediction is used. The
      // inlier flags were decided at the solved pose, so they are decided again at the
      // prediction: a handful of wrong matches that a pose fitted to them lets through
      // would otherwise be attached to the new keyframe, whose only other constraint is
      // the motion factor, and the window solve would turn the keyframe towards them
      // (measured: 0.05 rad of yaw from one such match per frame over a 6-frame loss,
      // kept for the rest of the run; tests/test_window.cpp "every track is lost").
      T_cw = T_pred_wc.Inverse();
      ++health_.degraded_frames;
      for (std::uint32_t k = 0; k < n_track; ++k) {
        TrackingObservation& t = track_obs_[k];
        double chi2 = 0.0;
        t.inlier = ReprojectionChi2(cam_, T_cw, t.X, t.z, t.stereo, cfg_.sigma_px, &chi2) &&
                   chi2 <= (t.stereo ? cfg_.chi2_stereo : cfg_.chi2_mono);
      }
    } else if (gate) {
      // Enough inliers, but the pose jumped where no motion the prior allows could take it
      // (measured over 20,000 soak frames: after two good frames, normal frames of every
      // scenario stay below 23 but for two at 64 and 67 with 15-23 inliers; the kidnappings
      // of leave_view land at 58-720). The images may be right (a jump followed) or fit a wrong
      // pose (a far wall: rotation and translation trade), and the frame cannot tell which;
      // it keeps the tracked pose, and says so. Over two frames in a row the sum is tested:
      // a tracker held back by its prior follows a jump over two frames (a 32-landmark pool:
      // 16 then 43, 41 then 30), which normal frames, below 23, do not reach.
      jumped = true;
      ++health_.motion_gate_frames;
    }
    // Mark tracking outliers: they are not attached to a new keyframe, unless near enough.
    std::uint32_t t = 0;
    // Widened only where the tracked pose is well supported: on a good frame with at least
    // 3 x min_tracked inliers. In a starved pool (32 landmarks, leave_view brutal soak
    // segments) the wider attach moved the window enough that 2 of 14 kidnappings went
    // unflagged (two-frame chi-square 46.6 against the gate of 50).
    const bool widen = !degraded && !jumped && cfg_.attach_chi2_scale > 1.0 && inliers >= 3 * cfg_.min_tracked;
    for (std::uint32_t v = 0; v < n_valid; ++v) {
      if (!track_handles_[v].valid()) continue;
      const TrackingObservation& to = track_obs_[t++];
      if (to.inlier) continue;
      // to.chi2 is at the tracked pose, which a frame that is neither degraded nor jumped keeps.
      const bool attach = widen && to.chi2 <= cfg_.attach_chi2_scale * (to.stereo ? cfg_.chi2_stereo : cfg_.chi2_mono);
      attach_[v] = attach ? kAttachBeyondGate : kNotAttached;
    }
  }
  // 3. Keyframe decision.
  ++frames_since_kf_;
  bool make_kf = first;
  if (!first) {
    const Keyframe& last = kf_[num_kf_ - 1];
    const double ratio = last.observations_at_insert > 0
                             ? static_cast<double>(inliers) / last.observations_at_insert
                             : 0.0;
    // Median parallax over the tracked inliers seen in the last keyframe.
    double med = 0.0;
    std::uint32_t cnt = 0;
    double vals[kMaxFeatures];
    std::uint32_t t = 0;
    for (std::uint32_t v = 0; v < n_valid; ++v) {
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
    make_kf = (degraded && n_valid > 0) || ratio < cfg_.min_tracked_ratio ||
              med > cfg_.min_parallax_px || frames_since_kf_ >= cfg_.max_frame_gap;
  }
  if (make_kf) {
    if (num_kf_ >= cfg_.max_keyframes) {
      if (cfg_.mode == WindowMode::kFixed) {
        DropOldestKeyframe();
      } else {
        MarginalizeOldestKeyframe();
      }
    }
    InsertKeyframe(f, T_cw, n_valid);
    res.keyframe = true;
    if (num_kf_ >= 2) {
      res.termination = SolveWindow(now, now_ctx, deadline_ns);
      RemoveOutliers();
    }
    T_cw = kf_[num_kf_ - 1].T_cw;
    frames_since_kf_ = 0;
  }
  res.T_wc = T_cw.Inverse();
  res.tracked = inliers;
  const bool flagged = degraded || jumped;
  prev_inliers_ = flagged ? 0u : inliers;  // after a degraded frame the map starts over: no collapse test
  prev_near_inliers_ = flagged ? 0u : near_inliers;
  prev_motion_chi2_ = flagged || from_frontend ? 0.0 : res.motion_chi2;
  good_run_ = first || flagged || from_frontend ? 0u : good_run_ + 1u;
  res.quality = first ? PoseQuality::kInitial : (flagged ? PoseQuality::kDegraded : PoseQuality::kGood);
  if (jumped && have_prev_ && last_t_ > prev_t_) {
    // A jump is not a velocity: the next prediction carries the motion from before it.
    prev_T_wc_ = res.T_wc * (last_T_wc_.Inverse() * prev_T_wc_);
    prev_t_ = f.timestamp_ns - (last_t_ - prev_t_);
  } else {
    prev_T_wc_ = last_T_wc_;
    prev_t_ = last_t_;
    have_prev_ = have_last_;
  }
  last_T_wc_ = res.T_wc;
  last_t_ = f.timestamp_ns;
  have_last_ = true;
  return res;
}

}  // namespace swba
