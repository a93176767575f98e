// StereoFrontend's relocalisation: the frame-to-frame motion measured without any motion
// assumption, for when every guess of TrackPrevious was wrong (a reversal or a stop at
// speed, a long gap). BRIEF descriptors of the previous frame's failed stereo features are
// matched against the strongest corners of the new frame (brief.hpp); the matches are
// stereo matched over the full disparity range and fitted by the same stereo RANSAC as the
// outlier rejection (3-point rigid fit, scored by reprojection into the new pair). The
// motion then re-predicts the failed tracks for LK, so the tracks (and their landmarks)
// continue. docs/frontend.md, "Relocalisation".
//
// Bounded: at most kMaxFeatures descriptors per side, kMaxFeatures x kMaxFeatures Hamming
// distances, one full-range stereo search per match, kRansacIterations samples; within the
// frame's ZNCC, RANSAC and LK caps (docs/frontend.md, "Work caps").
#include <algorithm>
#include <cmath>

#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/ransac.hpp"

namespace swba::frontend {

int StereoFrontend::RelocaliseTrainSet() noexcept {
  // Every stereo feature of the previous frame (a survivor of pass 1 is a match as good as
  // a failed one for measuring the motion).
  const StereoPinhole& cam = rect_.model;
  const ImageView level1 = pyr_[1 - cur_].Level(1).View();
  int n = 0;
  for (const Track& p : tracks_[1 - cur_]) {
    if (!std::isfinite(p.disparity) || !(p.disparity > 0.0f)) continue;
    Vec3 X;
    const double u = static_cast<double>(p.u);
    if (!cam.Triangulate(Vec3(u, static_cast<double>(p.v), u - static_cast<double>(p.disparity)), &X)
             .ok()) {
      continue;
    }
    if (!ComputeBrief(level1, p.u, p.v, &reloc_.train[n])) continue;
    reloc_.train_point[n] = X;
    ++n;
  }
  return n;
}

int StereoFrontend::RelocaliseQuerySet() noexcept {
  // The strongest corner of every half grid cell of the new image (occupied or not: a
  // failed track's true position may lie next to a surviving one), the kMaxRelocQuery
  // strongest kept.
  const ImageView img = pyr_[cur_].Level(0).View();
  const ImageView level1 = pyr_[cur_].Level(1).View();
  const int w = img.width, h = img.height, cell = std::max(8, config_.grid_cell_px / 2);
  const int cols = (w + cell - 1) / cell, rows = (h + cell - 1) / cell;
  std::size_t count = 0;
  for (int gy = 0; gy < rows; ++gy) {
    for (int gx = 0; gx < cols; ++gx) {
      int bx = -1, by = -1;
      const float best = BestCornerInRect(
          img, left_mask_.data(), gx * cell, gy * cell, std::min((gx + 1) * cell, w),
          std::min((gy + 1) * cell, h), config_.detector == DetectorKind::kFast ? 0 : 1,
          config_.fast_threshold, config_.shi_tomasi_min, &bx, &by);
      if (bx < 0 || count >= reloc_candidates_.size()) continue;
      Candidate& c = reloc_candidates_[count++];
      c.score = best;
      c.u = static_cast<float>(bx);
      c.v = static_cast<float>(by);
      c.cell = gy * cols + gx;
    }
  }
  const auto end = reloc_candidates_.begin() + static_cast<std::ptrdiff_t>(count);
  std::sort(reloc_candidates_.begin(), end, [](const Candidate& a, const Candidate& b) {
    return a.score != b.score ? a.score > b.score : a.cell < b.cell;
  });
  int n = 0;
  for (std::size_t i = 0; i < count && n < kMaxRelocQuery; ++i) {
    const Candidate& c = reloc_candidates_[i];
    if (!ComputeBrief(level1, c.u, c.v, &reloc_.query[n])) continue;
    reloc_.query_u[n] = c.u;
    reloc_.query_v[n] = c.v;
    ++n;
  }
  return n;
}

bool StereoFrontend::Relocalise(Mat3* R, Vec3* t) noexcept {
  if (pyr_[0].levels() < 2) return false;  // the descriptors live on level 1
  // The RANSAC cap: the pass is skipped when it would leave the rejection too few hypotheses
  // (nothing else takes any before this pass's fit).
  const int grant = RansacGrant(kRansacIterations);
  if (grant == 0) return false;
  const int n_train = RelocaliseTrainSet();
  if (n_train < config_.relocalisation_min_inliers) return false;
  const int n_query = RelocaliseQuerySet();
  const DescriptorMatchParams mp;
  const int n_match =
      MatchDescriptors(reloc_.query, n_query, reloc_.train, n_train, mp, reloc_.match);
  health_.totals.relocalisation_matches += static_cast<std::uint64_t>(n_match);
  if (n_match < config_.relocalisation_min_inliers) return false;

  // Each match stereo matched over the full range: the new frame's 3D point and (uL, vL, uR).
  const StereoPinhole& cam = rect_.model;
  const ImageView l = pyr_[cur_].Level(0).View();
  const ImageView r = right_view_.View();
  StaticVector<PointPair, kMaxFeatures> pairs;
  Vec3 dst[kMaxFeatures];  // <= one pair per train descriptor (mutual matches)
  // The ZNCC cap: the full-range searches leave room for every previous track's tracked
  // search (+- tracked_search_px, both directions) in MatchStereo.
  const int track_reserve = static_cast<int>(tracks_[1 - cur_].size()) * 2 *
                            (2 * config_.stereo.tracked_search_px + 1);
  for (int i = 0; i < n_query; ++i) {
    if (reloc_.match[i] < 0) continue;
    const float u = reloc_.query_u[i], v = reloc_.query_v[i];
    const int span = std::min(config_.stereo.max_disparity_px,
                              static_cast<int>(u) - kStereoHalfWindow) + 1;
    if (span > 0 && !ZnccAdmit(2 * span, track_reserve)) {
      ++health_.totals.zncc_cap_reloc;
      continue;
    }
    float d = 0.0f;
    if (MatchAlongRow(l, r, static_cast<int>(u), static_cast<int>(v), 0,
                      config_.stereo.max_disparity_px, config_.stereo, &d,
                      &health_.last.zncc_evaluations) != StereoOutcome::kOk ||
        !RightValid(u - d, v)) {
      continue;
    }
    const Vec3 uvu(static_cast<double>(u), static_cast<double>(v), static_cast<double>(u - d));
    Vec3 X;
    if (!cam.Triangulate(uvu, &X).ok()) continue;
    PointPair pp;
    pp.p_prev = reloc_.train_point[reloc_.match[i]];
    pp.uvu_cur = uvu;
    dst[pairs.size()] = X;
    (void)pairs.push_back(pp);
  }
  bool inlier[kMaxFeatures];
  const RansacResult res =
      RansacRigid(cam, pairs, dst, config_.ransac_threshold_px,
                  0x85ebca6bu ^ static_cast<std::uint32_t>(frame_index_), inlier, grant);
  health_.last.ransac_iterations += res.iterations;
  if (!res.ok || res.inliers < config_.relocalisation_min_inliers) return false;
  *R = res.R;
  *t = res.t;
  return true;
}

}  // namespace swba::frontend
