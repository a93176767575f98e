// StereoFrontend's temporal tracking (TrackPrevious) and stereo matching (MatchStereo): where
// each previous feature is expected in the new frame and at what scale, LK from there, the
// fallbacks when that expectation is wrong, and the disparity search around what the motion
// predicts. docs/frontend.md, "Temporal tracking".
#include <algorithm>
#include <cmath>

#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/ransac.hpp"

namespace swba::frontend {
namespace {

// A predicted scale within this of 1 tracks with the unscaled template: 1 % of the 11 px
// template is 0.05 px at its edge, below what LK resolves, and the unscaled template shares
// one set of bilinear weights (the EuRoC and sim rigs stay on that path).
constexpr float kMinScaleChange = 0.01f;
// A second guess within 1 px of one already tried repeats it: not tried again [px^2].
constexpr float kSameGuessPx2 = 1.0f;
// A RANSAC fit granted fewer hypotheses than this is not run (with half the points outliers
// 8 samples all miss with 0.875^8 = 34 %: not worth a motion pass).
constexpr int kRansacMinGrant = 8;

inline float Dist2(float au, float av, float bu, float bv) {
  return (au - bu) * (au - bu) + (av - bv) * (av - bv);
}

}  // namespace

bool StereoFrontend::PredictTrack(const Track& p, float disparity, const Mat3& R, const Vec3& t,
                                  Guess* g) noexcept {
  const StereoPinhole& cam = rect_.model;
  const double u = static_cast<double>(p.u), v = static_cast<double>(p.v);
  Vec3 uvu;
  float scale = 1.0f;
  if (disparity > 0.0f) {
    Vec3 X;
    if (!cam.Triangulate(Vec3(u, v, u - static_cast<double>(disparity)), &X).ok()) return false;
    const Vec3 Y = R * X + t;
    if (!cam.Project(Y, &uvu).ok()) return false;
    // The patch grows as the point comes closer: its size goes with 1 / depth.
    scale = static_cast<float>(X.z() / Y.z());
  } else {
    // At zero disparity (beyond the stereo resolution) the point is at infinity: only the
    // rotation moves it, and its patch keeps its size.
    const Vec3 ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
    if (!cam.Project(R * ray, &uvu).ok()) return false;
  }
  if (!cam.InImage(uvu.x(), uvu.y())) return false;
  g->u = static_cast<float>(uvu.x());
  g->v = static_cast<float>(uvu.y());
  g->disparity = disparity > 0.0f ? static_cast<float>(uvu.x() - uvu.z()) : 0.0f;
  g->scale = 1.0f;
  g->size_ratio = scale;
  if (config_.predicted_scale && std::fabs(scale - 1.0f) >= kMinScaleChange) {
    if (scale < kLkMinScale || scale > kLkMaxScale) ++health_.totals.scale_clamped;
    g->scale = std::clamp(scale, kLkMinScale, kLkMaxScale);
    ++health_.totals.scale_predicted;
  }
  return true;
}

float StereoFrontend::NeighbourDisparity(float u, float v) const noexcept {
  // The nearest stereo feature of the previous frame within mono_depth_radius_px: a mono
  // feature most likely lies on the same surface (bounded: one pass over <= kMaxFeatures).
  const float r = static_cast<float>(config_.mono_depth_radius_px);
  float best = r * r, d = NAN;
  for (const Track& q : tracks_[1 - cur_]) {
    if (!std::isfinite(q.disparity)) continue;
    const float e = Dist2(q.u, q.v, u, v);
    if (e < best) {
      best = e;
      d = q.disparity;
    }
  }
  return d;
}

bool StereoFrontend::GuessFor(const Track& p, const Mat3& R, const Vec3& t, Guess* g) noexcept {
  if (std::isfinite(p.disparity)) return PredictTrack(p, p.disparity, R, t, g);
  if (config_.mono_depth_radius_px <= 0) return false;
  const float d = NeighbourDisparity(p.u, p.v);
  if (!std::isfinite(d) || !PredictTrack(p, d, R, t, g)) return false;
  g->disparity = NAN;  // not this feature's own depth: no disparity to search around
  ++health_.totals.mono_depth_guess;
  return true;
}

StereoFrontend::Attempt StereoFrontend::TryTrack(const Track& p, const Guess& g, float* u,
                                                 float* v) noexcept {
  // LK from the guess, then the forward-backward check (Kalal et al., "Forward-backward
  // error", ICPR 2010): tracked back with the inverse scale, the point must return.
  const ImagePyramid& from = pyr_[1 - cur_];
  const ImagePyramid& to = pyr_[cur_];
  int& work = health_.last.lk_iterations;
  const LkOutcome r =
      TrackPointScaled(from, to, p.u, p.v, g.u, g.v, g.scale, config_.lk, u, v, &work);
  switch (r) {
    case LkOutcome::kOk:
      break;
    case LkOutcome::kOutOfImage:
      return Attempt::kOutOfImage;
    case LkOutcome::kLowTexture:
      return Attempt::kLowTexture;
    default:
      return Attempt::kDiverged;
  }
  float bu = 0.0f, bv = 0.0f;
  const LkOutcome b =
      TrackPointScaled(to, from, *u, *v, p.u, p.v, 1.0f / g.scale, config_.lk, &bu, &bv, &work);
  if (b != LkOutcome::kOk || Dist2(bu, bv, p.u, p.v) > config_.fb_max_px * config_.fb_max_px) {
    return Attempt::kFbRejected;
  }
  return Attempt::kOk;
}

void StereoFrontend::AcceptTrack(const Track& p, float u, float v, float pred_disparity,
                                 float size_ratio) noexcept {
  if (!LeftValid(u, v)) {
    ++health_.totals.left_valid_area;
    MapStore(p.id, p.u, p.v, p.disparity, p.length);
    EndTrack(p);
    return;
  }
  Track t;
  t.id = p.id;
  t.u = u;
  t.v = v;
  t.disparity = NAN;
  t.pred_disparity = pred_disparity;
  t.prev_u = p.u;
  t.prev_v = p.v;
  t.prev_disparity = p.disparity;
  t.length = p.length + 1;
  t.fresh = false;
  RefineAnchored(p, size_ratio, &t);
  (void)tracks_[cur_].push_back(t);
  ++health_.totals.tracked;
  ++health_.last.tracked;
}

void StereoFrontend::RefineAnchored(const Track& p, float size_ratio, Track* t) noexcept {
  // The chained LK tracks from the previous frame's position, so each frame's sub-pixel
  // error becomes the next frame's template centre and the errors add up along the track.
  // Refined against the template of the frame its anchor was taken in, the point's error
  // stays that of one LK solve whatever the track's length. Translation-only against a
  // template of another frame is right while the patch keeps its scale: once the predicted
  // scale since the anchor (the product of the guesses' size ratios; NaN when a step's was
  // not predicted) has moved by kMinScaleChange (below which the chained LK takes no scale
  // either), or the refinement fails or lands farther than the forward-backward tolerance
  // from the chained point, the anchor is taken again in this frame (docs/frontend.md,
  // "Anchored refinement").
  if (!config_.anchor_refinement) return;
  if (!p.anchor.valid && std::isfinite(size_ratio)) {
    // The track's first step: its anchor is its first frame's patch.
    t->anchor_scale = size_ratio;
    (void)MakeLkAnchor(pyr_[1 - cur_].Level(0).View(), p.u, p.v, &t->anchor);
    return;
  }
  t->anchor = p.anchor;
  t->anchor_scale = p.anchor_scale * size_ratio;  // NaN (scale not predicted): renewed
  if (t->anchor.valid && std::fabs(t->anchor_scale - 1.0f) < kMinScaleChange && LkAdmit(0)) {
    float ru = 0.0f, rv = 0.0f;
    const LkOutcome r = RefineToAnchor(t->anchor, pyr_[cur_].Level(0).View(), t->u, t->v,
                                       config_.lk, &ru, &rv, &health_.last.lk_iterations);
    if (r == LkOutcome::kOk &&
        Dist2(ru, rv, t->u, t->v) <= config_.fb_max_px * config_.fb_max_px && LeftValid(ru, rv)) {
      t->u = ru;
      t->v = rv;
      ++health_.totals.anchor_refined;
      return;
    }
  }
  ++health_.totals.anchor_renewed;
  t->anchor_scale = 1.0f;
  (void)MakeLkAnchor(pyr_[cur_].Level(0).View(), t->u, t->v, &t->anchor);
}

void StereoFrontend::FailTrack(const Track& p, Attempt a) noexcept {
  switch (a) {
    case Attempt::kOutOfImage:
      ++health_.totals.lk_out_of_image;
      break;
    case Attempt::kLowTexture:
      ++health_.totals.lk_low_texture;
      break;
    case Attempt::kFbRejected:
      ++health_.totals.fb_rejected;
      break;
    case Attempt::kNoBudget:
      ++health_.totals.lk_cap_dropped;
      break;
    default:
      ++health_.totals.lk_diverged;
      break;
  }
  MapStore(p.id, p.u, p.v, p.disparity, p.length);
  EndTrack(p);
}

bool StereoFrontend::MeasureMotion(Mat3* R, Vec3* t) noexcept {
  // The tracks that came through pass 1 and were stereo before are matched now (MatchStereo
  // skips them later) and give the motion by the same RANSAC as RejectOutliers.
  const StereoPinhole& cam = rect_.model;
  StaticVector<PointPair, kMaxFeatures> pairs;
  Vec3 dst[kMaxFeatures];
  for (Track& tr : tracks_[cur_]) {
    if (!std::isfinite(tr.prev_disparity)) continue;
    MatchTrack(&tr);
    if (!std::isfinite(tr.disparity)) continue;
    const double u0 = static_cast<double>(tr.prev_u), u1 = static_cast<double>(tr.u);
    const Vec3 uvu_prev(u0, static_cast<double>(tr.prev_v),
                        u0 - static_cast<double>(tr.prev_disparity));
    const Vec3 uvu_cur(u1, static_cast<double>(tr.v), u1 - static_cast<double>(tr.disparity));
    Vec3 p_prev, p_cur;
    if (!cam.Triangulate(uvu_prev, &p_prev).ok() || !cam.Triangulate(uvu_cur, &p_cur).ok())
      continue;
    PointPair pp;
    pp.p_prev = p_prev;
    pp.uvu_cur = uvu_cur;
    dst[pairs.size()] = p_cur;
    (void)pairs.push_back(pp);
  }
  bool inlier[kMaxFeatures];
  const int grant = RansacGrant(kRansacIterations);  // the rejection's fit comes first
  if (grant == 0) return false;
  const RansacResult res =
      RansacRigid(cam, pairs, dst, config_.ransac_threshold_px,
                  0x9e3779b9u ^ static_cast<std::uint32_t>(frame_index_), inlier, grant);
  health_.last.ransac_iterations += res.iterations;
  if (!res.ok) return false;
  *R = res.R;
  *t = res.t;
  return true;
}

void StereoFrontend::TrackPrevious() noexcept {
  const VectorRef<Track>& previous = tracks_[1 - cur_];
  // Pass 1: every track from its guess. A stereo feature is moved by the motion prior (the
  // last frame's RANSAC motion scaled to this frame's interval: constant velocity in SE(3))
  // at its own depth, its template scaled by the predicted depth ratio; a mono one at the
  // depth of its nearest stereo neighbour, else by its previous image motion scaled the same
  // way; a fresh mono feature without neighbours from where it is. A guess whose LK fails is
  // retried from zero motion.
  StaticVector<std::uint16_t, kMaxFeatures> failed;
  Attempt failed_how[kMaxFeatures];
  Guess tried[kMaxFeatures];  // per failed track: the guess pass 1 tried
  // The LK cap (docs/frontend.md, "Work caps"): every track's first attempt comes before any
  // retry, so a retry runs only when the budget also covers the first attempts of the
  // tracks after it; a track whose first attempt the budget cannot cover ends (the last in
  // order: the youngest).
  for (std::size_t i = 0; i < previous.size(); ++i) {
    const Track& p = previous[i];
    if (!LkAdmit(0)) {
      FailTrack(p, Attempt::kNoBudget);
      continue;
    }
    Guess g{p.u, p.v, 1.0f, NAN};
    const bool predicted = motion_valid_ && GuessFor(p, pred_R_, pred_t_, &g);
    if (predicted) ++health_.totals.motion_prior_used;
    if (!predicted && !p.fresh) {
      g.u += (p.u - p.prev_u) * interval_ratio_;
      g.v += (p.v - p.prev_v) * interval_ratio_;
    }
    float u = 0.0f, v = 0.0f;
    Attempt a = TryTrack(p, g, &u, &v);
    const bool moved = predicted || !p.fresh;
    if (a == Attempt::kOk) {
      AcceptTrack(p, u, v, g.disparity, g.size_ratio);
      continue;
    }
    if (a != Attempt::kFbRejected && moved &&
        !LkAdmit(static_cast<int>(previous.size() - i - 1))) {
      ++health_.totals.lk_cap_retries;
    } else if (a != Attempt::kFbRejected && moved) {
      // The guess may be what failed: retry from zero motion.
      a = TryTrack(p, Guess{p.u, p.v, 1.0f, NAN}, &u, &v);
      if (a == Attempt::kOk) {
        AcceptTrack(p, u, v, NAN, NAN);
        continue;
      }
    }
    tried[failed.size()] = g;
    failed_how[failed.size()] = a;
    (void)failed.push_back(static_cast<std::uint16_t>(i));
  }
  RetryFailed(failed, failed_how, tried);
}

std::uint64_t StereoFrontend::Repredict(VectorRef<std::uint16_t>& failed, Attempt* failed_how,
                                        Guess* tried, const Mat3& R, const Vec3& t) noexcept {
  // Every failed track from where the motion (R, t) puts it, unless that repeats a guess
  // already tried; the ones that still fail stay in `failed` (compacted in order).
  const VectorRef<Track>& previous = tracks_[1 - cur_];
  std::uint64_t recovered = 0;
  std::size_t w = 0;
  for (std::size_t k = 0; k < failed.size(); ++k) {
    const Track& p = previous[failed[k]];
    Guess g{p.u, p.v, 1.0f, NAN};
    float u = 0.0f, v = 0.0f;
    if (GuessFor(p, R, t, &g) && Dist2(g.u, g.v, tried[k].u, tried[k].v) > kSameGuessPx2 &&
        Dist2(g.u, g.v, p.u, p.v) > kSameGuessPx2) {
      if (!LkAdmit(0)) {
        ++health_.totals.lk_cap_retries;
      } else if (TryTrack(p, g, &u, &v) == Attempt::kOk) {
        ++recovered;
        AcceptTrack(p, u, v, g.disparity, g.size_ratio);
        continue;
      }
      tried[k] = g;
    }
    tried[w] = tried[k];
    failed_how[w] = failed_how[k];
    failed[w++] = failed[k];
  }
  while (failed.size() > w) failed.pop_back();
  return recovered;
}

void StereoFrontend::RetryFailed(VectorRef<std::uint16_t>& failed, Attempt* failed_how,
                                 Guess* tried) noexcept {
  const VectorRef<Track>& previous = tracks_[1 - cur_];
  auto many_failed = [&](std::size_t n_failed) {
    return config_.rescue_failed_fraction > 0.0f &&
           static_cast<int>(n_failed) >= config_.rescue_min_failed &&
           static_cast<float>(n_failed) >
               config_.rescue_failed_fraction * static_cast<float>(previous.size());
  };
  // Many failures mean the guesses were wrong for the whole image: no prior yet (the first
  // frames at speed), or one that no longer holds (a reversal, a stop, a dropped frame).
  // Pass 2 (re-prediction): the tracks that did come through (mostly far ones, which move
  // little under any motion) measure the motion, which re-predicts the failed ones at their
  // depths and scales.
  bool motion_measured = false;
  if (config_.reprediction && many_failed(failed.size())) {
    ++health_.totals.reprediction_runs;
    Mat3 R;
    Vec3 t;
    motion_measured = MeasureMotion(&R, &t);
    if (!motion_measured) {
      ++health_.totals.reprediction_no_motion;
    } else {
      SetSearchMotion(R, t);
      health_.totals.reprediction_recovered += Repredict(failed, failed_how, tried, R, t);
    }
  }
  // Pass 3 (relocalisation): still many failures and too few came through to measure the
  // motion (a long gap, a jump, everything near lost at once): the motion is measured by
  // descriptor matching, which assumes nothing about it (frontend_relocalise.cpp), and
  // re-predicts the failed tracks.
  if (config_.relocalisation && !motion_measured && many_failed(failed.size())) {
    ++health_.totals.relocalisation_runs;
    Mat3 R;
    Vec3 t;
    if (!Relocalise(&R, &t)) {
      ++health_.totals.relocalisation_no_motion;
    } else {
      SetSearchMotion(R, t);
      health_.totals.relocalisation_recovered += Repredict(failed, failed_how, tried, R, t);
    }
  }
  // Pass 4 (rescue): still many failures and no motion measured: an angular
  // acceleration (the start of a turn, or a dropped frame in one). A rotation moves every
  // pixel by about the same amount, which the coarsest level measures in one exhaustive
  // search; the failed tracks are retried from that shift.
  float shift_u = 0.0f, shift_v = 0.0f;
  bool have_shift = false;
  if (many_failed(failed.size())) {
    ++health_.totals.rescue_runs;
    have_shift = MeasureShift(&shift_u, &shift_v);
    if (!have_shift) ++health_.totals.rescue_no_shift;
  }
  for (std::size_t k = 0; k < failed.size(); ++k) {
    const Track& p = previous[failed[k]];
    Attempt a = failed_how[k];
    // A shift within a pixel of zero repeats the zero-motion retry: skip it.
    const bool retry = have_shift && shift_u * shift_u + shift_v * shift_v > kSameGuessPx2;
    if (retry && !LkAdmit(0)) {
      ++health_.totals.lk_cap_retries;
    } else if (retry) {
      float u = 0.0f, v = 0.0f;
      a = TryTrack(p, Guess{p.u + shift_u, p.v + shift_v, 1.0f, NAN}, &u, &v);
      if (a == Attempt::kOk) {
        ++health_.totals.rescue_recovered;
        AcceptTrack(p, u, v, NAN, NAN);
        continue;
      }
    }
    FailTrack(p, a);
  }
}

bool StereoFrontend::MeasureShift(float* shift_u, float* shift_v) const noexcept {
  const ImagePyramid& from = pyr_[1 - cur_];
  const ImagePyramid& to = pyr_[cur_];
  const int top = std::min(from.levels(), to.levels()) - 1;
  const int scale = 1 << top;
  const ImageView a = from.Level(top).View(), b = to.Level(top).View();
  // The searched range, bounded so that the compared area keeps half the level's size.
  const int r = std::clamp(std::min((config_.rescue_max_shift_px + scale - 1) / scale,
                                    (std::min(a.width, a.height) - 8) / 4),
                           1, kMaxGlobalShift);
  // About 3000 samples whatever the resolution (KITTI's top level is 2.5x EuRoC's).
  const int stride =
      std::max(1, static_cast<int>(std::sqrt(static_cast<double>(a.width * a.height) / 3000.0)));
  float sx = 0.0f, sy = 0.0f;
  if (!EstimateGlobalShift(a, b, r, stride, &sx, &sy)) return false;
  // Level-l shifts scale by 2^l (x_l = (x_0 + 0.5) / 2^l - 0.5).
  *shift_u = sx * static_cast<float>(scale);
  *shift_v = sy * static_cast<float>(scale);
  return true;
}

void StereoFrontend::MatchTrack(Track* t) noexcept {
  if (t->matched) return;
  t->matched = true;
  const ImageView l = pyr_[cur_].Level(0).View();
  const ImageView r = right_view_.View();
  const StereoParams& sp = config_.stereo;
  // A tracked feature is searched around its previous disparity and, when the motion
  // predicted another (a point 10 m ahead at 3.6 m per frame goes from 38 to 59 px on KITTI),
  // up to that one: the range spans both, +- tracked_search_px.
  int d_min = 0, d_max = sp.max_disparity_px;
  if (std::isfinite(t->prev_disparity)) {
    float lo = t->prev_disparity, hi = t->prev_disparity;
    if (config_.predicted_disparity && std::isfinite(t->pred_disparity)) {
      if (std::fabs(t->pred_disparity - t->prev_disparity) > 0.5f)
        ++health_.totals.disparity_predicted;
      lo = std::min(lo, t->pred_disparity);
      hi = std::max(hi, t->pred_disparity);
    }
    d_min = std::max(0, static_cast<int>(std::lround(lo)) - sp.tracked_search_px);
    d_max = std::min(sp.max_disparity_px, static_cast<int>(std::lround(hi)) + sp.tracked_search_px);
  }
  const int x = static_cast<int>(std::lround(t->u)), y = static_cast<int>(std::lround(t->v));
  // The ZNCC cap: the search at its worst (both directions over the range MatchAlongRow
  // keeps); the tracks come before the new features in tracks_, so new ones stay mono first.
  const int span = std::min(d_max, x - kStereoHalfWindow) - d_min + 1;
  if (span > 0 && !ZnccAdmit(2 * span, 0)) {
    ++health_.totals.zncc_cap_mono;
    return;
  }
  float d = 0.0f;
  const StereoOutcome o =
      MatchAlongRow(l, r, x, y, d_min, d_max, sp, &d, &health_.last.zncc_evaluations);
  switch (o) {
    case StereoOutcome::kOk:
      if (!RightValid(t->u - d, t->v)) {
        ++health_.totals.stereo_right_invalid;
      } else {
        t->disparity = d;
      }
      break;
    case StereoOutcome::kOutOfRange:
      ++health_.totals.stereo_out_of_range;
      break;
    case StereoOutcome::kLowScore:
      ++health_.totals.stereo_low_score;
      break;
    case StereoOutcome::kAmbiguous:
      ++health_.totals.stereo_ambiguous;
      break;
    case StereoOutcome::kLeftRight:
      ++health_.totals.stereo_left_right;
      break;
    case StereoOutcome::kFlat:
      ++health_.totals.stereo_flat;
      break;
  }
}

bool StereoFrontend::LkAdmit(int reserve) noexcept {
  const std::int64_t need = static_cast<std::int64_t>(health_.last.lk_iterations) +
                            static_cast<std::int64_t>(1 + reserve) * lk_attempt_max_;
  if (need <= config_.max_lk_iterations) return true;
  lk_capped_ = true;
  return false;
}

bool StereoFrontend::ZnccAdmit(int evaluations, int reserve) noexcept {
  const std::int64_t need = static_cast<std::int64_t>(health_.last.zncc_evaluations) + evaluations + reserve;
  if (need <= config_.max_zncc_evaluations) return true;
  zncc_capped_ = true;
  return false;
}

int StereoFrontend::RansacGrant(int reserve) noexcept {
  // The frame's three fits in order: re-prediction's motion, relocalisation's, the outlier
  // rejection's. The motion passes keep kRansacIterations for the rejection (reserve).
  const int left = config_.max_ransac_iterations - health_.last.ransac_iterations - reserve;
  const int grant = std::min(kRansacIterations, left);
  if (grant >= kRansacIterations) return grant;
  ransac_capped_ = true;
  if (grant < kRansacMinGrant) {
    if (reserve > 0) ++health_.totals.ransac_cap_passes;
    return 0;
  }
  ++health_.totals.ransac_cap_reduced;
  return grant;
}

void StereoFrontend::FinishCaps() noexcept {
  FrontendCounters& c = health_.totals;
  const FrameStats& f = health_.last;
  c.lk_cap_frames += lk_capped_ ? 1u : 0u;
  c.zncc_cap_frames += zncc_capped_ ? 1u : 0u;
  c.ransac_cap_frames += ransac_capped_ ? 1u : 0u;
  c.lk_iterations_max = std::max(c.lk_iterations_max, static_cast<std::uint64_t>(f.lk_iterations));
  c.detect_cells_max = std::max(c.detect_cells_max, static_cast<std::uint64_t>(f.detect_cells));
  c.zncc_evaluations_max = std::max(c.zncc_evaluations_max, static_cast<std::uint64_t>(f.zncc_evaluations));
  c.ransac_iterations_max = std::max(c.ransac_iterations_max, static_cast<std::uint64_t>(f.ransac_iterations));
}

void StereoFrontend::MatchStereo() noexcept {
  for (Track& t : tracks_[cur_]) MatchTrack(&t);
}

}  // namespace swba::frontend
