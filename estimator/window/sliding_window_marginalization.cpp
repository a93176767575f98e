// The oldest keyframe leaving the window (see sliding_window.hpp and docs/estimator.md,
// "Fixed mode" and "Marginalize mode"): dropped with its observations in fixed mode, or
// marginalized into the dense pose prior in marginalize mode, with the observations of the
// landmarks that stay carried to a keyframe still in the window (CarryObservation).
//
// MarginalizeOldestKeyframe folds keyframe 0, every landmark it observes (all of their
// observations) and the motion factor 0 -> 1 into a dense Gaussian prior on keyframes
// 1..K-1; a landmark the newest keyframe still sees stays, keyframe 0's observation of it
// being carried (or dropped) instead:
//   1. linearize those factors with Jacobians at the first estimates x0 (FEJ: a pose
//      already in the prior keeps its T0; the others enter at their current value) and
//      residuals at the current state moved to x0 by the same Jacobians
//      (BeginMarginalization, FoldLandmark, FoldMotionFactors);
//   2. eliminate each landmark's 3x3 block (Schur), as the solver does (FoldLandmark);
//   3. add the old prior (FoldOldPrior); eliminate keyframe 0's 6x6 block
//      (pseudo-inverse) and keep the rest as the new prior (ReplacePrior);
//   4. symmetrize, and clamp negative eigenvalues so the prior stays PSD
//      (MarginalizeLeading, estimator/ba/marginalization.cpp).
#include <cmath>

#include "estimator/ba/marginalization.hpp"
#include "estimator/window/sliding_window.hpp"

namespace swba {

namespace {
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

template <typename T>
void ShiftLeft(T* a, bool* valid, std::uint32_t n) {
  for (std::uint32_t k = 0; k + 1 < n; ++k) {
    a[k] = a[k + 1];
    valid[k] = valid[k + 1];
  }
  valid[0] = false;  // the factor into the new oldest keyframe has no predecessor
}
}  // namespace

// One marginalization's linearization points: the first estimates x0 of the window's
// keyframes and the current state's offset from them. The dense H, b over the window
// being built are marg_H_, marg_b_ (6 K square).
struct SlidingWindowEstimator::MarginalizationFrame {
  std::uint32_t K = 0;
  int n = 0;  // 6 K
  SE3 lin[kMaxKeyframes];
  Vec6 dx_c[kMaxKeyframes];  // current state relative to the first estimate
  bool k0_fixed = false;     // keyframe 0 is the gauge: a constant, not a variable
};

void SlidingWindowEstimator::DropOldestKeyframe() noexcept {
  const std::uint32_t id = kf_[0].id;
  pool_.ForEach([&](Handle h, Landmark& lm) {
    lm.obs.erase_if_not([&](const LandmarkObs& o) { return o.kf_id != id; });
    if (lm.obs.empty()) {
      RemoveLandmark(h);
      ++health_.landmarks_dropped;
    }
  });
  ShiftOutOldestKeyframe();
  ++health_.keyframes_dropped;
}

void SlidingWindowEstimator::MarginalizeOldestKeyframe() noexcept {
  MarginalizationFrame mf;
  BeginMarginalization(&mf);
  pool_.ForEach([&](Handle h, Landmark& lm) { FoldLandmark(mf, h, &lm); });
  FoldMotionFactors(mf);
  FoldOldPrior(mf);
  ReplacePrior(mf);
  ShiftOutOldestKeyframe();
  ++health_.marginalizations;
}

void SlidingWindowEstimator::BeginMarginalization(MarginalizationFrame* mf) noexcept {
  const std::uint32_t K = num_kf_;
  mf->K = K;
  mf->n = 6 * static_cast<int>(K);
  Eigen::Map<Eigen::MatrixXd> H(marg_H_, mf->n, mf->n);
  Eigen::Map<Eigen::VectorXd> b(marg_b_, mf->n);
  H.setZero();
  b.setZero();
  for (std::uint32_t k = 0; k < K; ++k) mf->lin[k] = kf_[k].T_cw;
  for (std::uint32_t k = 0; k < prior_n_; ++k) mf->lin[prior_index_[k]] = prior_T0_[k];
  for (std::uint32_t k = 0; k < K; ++k) mf->dx_c[k] = (kf_[k].T_cw * mf->lin[k].Inverse()).Log();
  mf->k0_fixed = prior_n_ == 0;
}

void SlidingWindowEstimator::FoldLandmark(const MarginalizationFrame& mf, Handle h,
                                          Landmark* lm) noexcept {
  const std::uint32_t id0 = kf_[0].id;
  bool seen_by_0 = false, seen_by_newest = false;
  for (const LandmarkObs& o : lm->obs) {
    seen_by_0 = seen_by_0 || o.kf_id == id0;
    seen_by_newest = seen_by_newest || o.kf_id == kf_[mf.K - 1].id;
  }
  if (!seen_by_0) return;
  if (cfg_.keep_tracked_landmarks && seen_by_newest && lm->obs.size() > 1) {
    // Still tracked: keep the landmark (and its refined position). The leaving keyframe's
    // observation of it is carried to the oldest keyframe that still sees it (default,
    // CarryObservation), or dropped. Dropping it loses the information that ties a long
    // track to the keyframes that left (docs/estimator.md, "Carried observations").
    if (cfg_.carry_observations) CarryObservation(lm);
    lm->obs.erase_if_not([&](const LandmarkObs& o) { return o.kf_id != id0; });
    ++health_.observations_dropped;
    return;
  }
  Eigen::Map<Eigen::MatrixXd> H(marg_H_, mf.n, mf.n);
  Eigen::Map<Eigen::VectorXd> b(marg_b_, mf.n);
  const double inv_sigma = 1.0 / cfg_.sigma_px;
  Mat3 V = Mat3::Zero();
  Vec3 g = Vec3::Zero();
  Mat63 W[kMaxKeyframes];
  int idx[kMaxKeyframes];
  int m = 0;
  for (const LandmarkObs& o : lm->obs) {
    const int i = KeyframeIndex(o.kf_id);
    if (i < 0) continue;
    // Jacobians at the first estimate, residual at the current state, re-expressed
    // around the first estimate: r0 = r(x_c) - J (x_c - x0) (see the top of this file).
    Vec3 uvu, uvu_c;
    Mat36 Jp;
    Mat3 Jx;
    if (!cam_.ProjectWorld(mf.lin[i], lm->X, &uvu, &Jp, &Jx).ok()) continue;
    if (!cam_.Project(kf_[i].T_cw * lm->X, &uvu_c).ok()) continue;
    Vec3 r = (uvu_c - o.z - Jp * mf.dx_c[i]) * inv_sigma;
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
    const bool carried = lm->carried.active && lm->carried.pose == o.kf_id;
    Mat6 Hc = Mat6::Zero();
    Vec6 bc = Vec6::Zero();
    Mat63 Wc = Mat63::Zero();
    if (carried) {
      const Vec3 pl = mf.lin[i] * lm->X;
      const Mat3 Rl = mf.lin[i].rotation().Matrix();
      Mat36 Jc;
      Jc.leftCols<3>().setIdentity();
      Jc.rightCols<3>() = -Hat(pl);
      const Vec3 g0 = lm->carried.Gradient(kf_[i].T_cw * lm->X) - lm->carried.H * (Jc * mf.dx_c[i]);
      V.noalias() += Rl.transpose() * lm->carried.H * Rl;
      g.noalias() += Rl.transpose() * g0;
      Hc.noalias() = Jc.transpose() * lm->carried.H * Jc;
      bc.noalias() = Jc.transpose() * g0;
      Wc.noalias() = Jc.transpose() * lm->carried.H * Rl;
    }
    if (i == 0 && mf.k0_fixed) continue;
    H.block<6, 6>(6 * i, 6 * i).noalias() += Jp.transpose() * Jp + Hc;
    b.segment<6>(6 * i).noalias() += Jp.transpose() * r + bc;
    W[m].noalias() = Jp.transpose() * Jx + Wc;
    idx[m++] = i;
  }
  // Its 3x3 block by the pseudo-inverse: a point seen once by a mono view (rank 2) must
  // take back the pose information along its ray, not leave it as if it were known.
  const double* Wp[kMaxKeyframes];
  for (int a = 0; a < m; ++a) Wp[a] = W[a].data();
  (void)EliminatePoint(V.data(), g.data(), Wp, idx, m, mf.n, H.data(), b.data());
  RemoveLandmark(h);
  ++health_.landmarks_marginalized;
}

void SlidingWindowEstimator::FoldMotionFactors(const MarginalizationFrame& mf) noexcept {
  // The motion-model and odometry factors 0 -> 1, linearized as the reprojections are.
  Eigen::Map<Eigen::MatrixXd> H(marg_H_, mf.n, mf.n);
  Eigen::Map<Eigen::VectorXd> b(marg_b_, mf.n);
  const RelativePoseFactor* factors[2] = {rel_valid_[1] ? &rel_[1] : nullptr,
                                          odo_valid_[1] ? &odo_[1] : nullptr};
  for (const RelativePoseFactor* f : factors) {
    if (f == nullptr || mf.K < 2) continue;
    Mat6 Ja, Jb;
    (void)f->Evaluate(mf.lin[0], mf.lin[1], &Ja, &Jb);
    const Vec6 r = f->Evaluate(kf_[0].T_cw, kf_[1].T_cw) - Ja * mf.dx_c[0] - Jb * mf.dx_c[1];
    H.block<6, 6>(6, 6).noalias() += Jb.transpose() * Jb;
    b.segment<6>(6).noalias() += Jb.transpose() * r;
    if (!mf.k0_fixed) {
      H.block<6, 6>(0, 0).noalias() += Ja.transpose() * Ja;
      H.block<6, 6>(0, 6).noalias() += Ja.transpose() * Jb;
      H.block<6, 6>(6, 0).noalias() += Jb.transpose() * Ja;
      b.segment<6>(0).noalias() += Ja.transpose() * r;
    }
  }
}

void SlidingWindowEstimator::FoldOldPrior(const MarginalizationFrame& mf) noexcept {
  if (prior_n_ == 0) return;
  Eigen::Map<Eigen::MatrixXd> H(marg_H_, mf.n, mf.n);
  Eigen::Map<Eigen::VectorXd> b(marg_b_, mf.n);
  const int m = 6 * static_cast<int>(prior_n_);
  Eigen::Map<const Eigen::MatrixXd> Hp(prior_H_, m, m);
  Eigen::Map<const Eigen::VectorXd> bp(prior_b_, m);
  for (std::uint32_t k = 0; k < prior_n_; ++k) {
    const int ik = 6 * static_cast<int>(prior_index_[k]);
    b.segment<6>(ik) += bp.segment<6>(6 * static_cast<int>(k));  // dx = 0 at the FEJ points
    for (std::uint32_t l = 0; l < prior_n_; ++l) {
      H.block<6, 6>(ik, 6 * static_cast<int>(prior_index_[l])) +=
          Hp.block<6, 6>(6 * static_cast<int>(k), 6 * static_cast<int>(l));
    }
  }
}

void SlidingWindowEstimator::ReplacePrior(const MarginalizationFrame& mf) noexcept {
  // Keyframe 0 is the leading 6x6 block. As the gauge constant its block is zero, and the
  // pseudo-inverse then removes nothing.
  const MarginalizeResult mr = MarginalizeLeading(marg_H_, marg_b_, mf.n, 6, prior_H_, prior_b_);
  if (mr.psd_repaired) ++health_.prior_psd_repairs;
  prior_n_ = mf.K - 1;
  for (std::uint32_t k = 0; k < prior_n_; ++k) {
    prior_index_[k] = k;  // window indices after ShiftOutOldestKeyframe
    prior_T0_[k] = mf.lin[k + 1];
  }
}

void SlidingWindowEstimator::ShiftOutOldestKeyframe() noexcept {
  for (std::uint32_t k = 0; k + 1 < num_kf_; ++k) kf_[k] = kf_[k + 1];
  ShiftLeft(rel_, rel_valid_, num_kf_);
  ShiftLeft(odo_, odo_valid_, num_kf_);
  --num_kf_;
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

}  // namespace swba
