#include "estimator/frontend/frontend.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "estimator/frontend/ransac.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba::frontend {
namespace {

// Features keep this far from the image border (and from invalid rectified pixels):
// the LK patch plus its gradient ring, the FAST circle and the ZNCC window all fit.
constexpr int kBorderPx = 8;

// Erodes a 0/1 mask by `r` pixels (separable min), in place, using `tmp` (same size).
void ErodeMask(std::vector<std::uint8_t>* mask, int w, int h, int r) {
  std::vector<std::uint8_t> tmp(mask->size(), 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t m = 1;
      for (int d = -r; d <= r && m; ++d) {
        const int xx = x + d;
        if (xx < 0 || xx >= w || (*mask)[static_cast<std::size_t>(y * w + xx)] == 0) m = 0;
      }
      tmp[static_cast<std::size_t>(y * w + x)] = m;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      std::uint8_t m = 1;
      for (int d = -r; d <= r && m; ++d) {
        const int yy = y + d;
        if (yy < 0 || yy >= h || tmp[static_cast<std::size_t>(yy * w + x)] == 0) m = 0;
      }
      (*mask)[static_cast<std::size_t>(y * w + x)] = m;
    }
  }
}

inline Vec3 Triangulate(const StereoPinhole& cam, float u, float v, float d, bool* ok) {
  Vec3 p;
  *ok = cam.Triangulate(Vec3(static_cast<double>(u), static_cast<double>(v), static_cast<double>(u) - static_cast<double>(d)),
                        &p)
            .ok();
  return p;
}

// The work caps' ranges (docs/frontend.md, "Work caps"). The LK cap must cover one attempt
// (forward and backward call at full depth), else no track could ever be followed.
Status CheckCaps(const FrontendConfig& c) {
  if (c.max_tracks < 1 || c.max_tracks > static_cast<int>(kMaxFeatures)) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 300] tracks", "max_tracks");
  }
  const int attempt = 2 * LkCallMaxWork(c.lk, c.lk.levels);
  if (c.max_lk_iterations < attempt || c.max_lk_iterations > 1000000) {
    return Status(StatusCode::kOutOfRange,
                  "must be in [2 lk.levels (1 + lk.max_iterations), 1000000] (88 with the default LK)",
                  "max_lk_iterations");
  }
  if (c.max_detect_cells < 1 || c.max_detect_cells > 4096) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 4096] cells", "max_detect_cells");
  }
  if (c.max_zncc_evaluations < 1024 || c.max_zncc_evaluations > 1000000) {
    return Status(StatusCode::kOutOfRange, "must be in [1024, 1000000]", "max_zncc_evaluations");
  }
  if (c.max_ransac_iterations < 16 || c.max_ransac_iterations > 3 * kRansacIterations) {
    return Status(StatusCode::kOutOfRange, "must be in [16, 192] hypotheses", "max_ransac_iterations");
  }
  if (c.max_map_searches < 1 || c.max_map_searches > 4096) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 4096] kept tracks", "max_map_searches");
  }
  return Status::Ok();
}

}  // namespace

Status StereoFrontend::Init(const StereoCalibration& calib, const FrontendConfig& config) noexcept {
  initialised_ = false;
  SWBA_RETURN_IF_ERROR(ComputeStereoRectification(calib, &rect_));
  if (config.grid_cell_px < 8 || config.grid_cell_px > 256) {
    return Status(StatusCode::kOutOfRange, "must be in [8, 256] px", "grid_cell_px");
  }
  if (config.pyramid_levels < 1 || config.pyramid_levels > kMaxPyramidLevels ||
      config.lk.levels < 1 || config.lk.levels > config.pyramid_levels) {
    return Status(StatusCode::kOutOfRange, "pyramid / LK levels out of range", "pyramid_levels");
  }
  if (config.lk.max_iterations < 1 || config.lk.max_iterations > 100) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 100]", "lk.max_iterations");
  }
  if (!(config.rescue_failed_fraction >= 0.0f && config.rescue_failed_fraction <= 1.0f) ||
      config.rescue_min_failed < 1 || config.rescue_max_shift_px < 1) {
    return Status(StatusCode::kOutOfRange, "fraction in [0, 1], counts >= 1", "rescue");
  }
  if (!(config.min_contrast >= 0.0f && config.min_contrast <= 128.0f) ||
      !(config.max_clipped_fraction >= 0.0f && config.max_clipped_fraction <= 1.0f)) {
    return Status(StatusCode::kOutOfRange, "contrast in [0, 128] grey, clipped fraction in [0, 1]",
                  "min_contrast");
  }
  if (config.mono_depth_radius_px < 0 || config.mono_depth_radius_px > 4096) {
    return Status(StatusCode::kOutOfRange, "must be in [0, 4096] px", "mono_depth_radius_px");
  }
  if (config.relocalisation_min_inliers < kRansacMinPoints ||
      config.relocalisation_min_inliers > static_cast<int>(kMaxFeatures)) {
    return Status(StatusCode::kOutOfRange, "must be in [6, 300]", "relocalisation_min_inliers");
  }
  if (config.map_capacity < 0 || config.map_capacity > 4096) {
    return Status(StatusCode::kOutOfRange, "must be in [0, 4096] tracks", "map_capacity");
  }
  if (config.map_search_radius_px < 2 || config.map_search_radius_px > 128) {
    return Status(StatusCode::kOutOfRange, "must be in [2, 128] px", "map_search_radius_px");
  }
  if (config.stereo.max_disparity_px < 1 || config.stereo.max_disparity_px > 511) {
    return Status(StatusCode::kOutOfRange, "must be in [1, 511] px", "stereo.max_disparity_px");
  }
  SWBA_RETURN_IF_ERROR(CheckCaps(config));
  config_ = config;
  calib_ = calib;
  const int w = rect_.model.width, h = rect_.model.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  memory_bytes_ = 0;
  for (ImagePyramid& p : pyr_) {
    SWBA_RETURN_IF_ERROR(p.Init(w, h, config.pyramid_levels));
    memory_bytes_ += n * 4 / 3;
  }
  right_storage_.assign(n, 0);
  right_view_ = MutableImageView{right_storage_.data(), w, h, w};
  left_mask_.assign(n, 1);
  right_mask_.assign(n, 1);
  memory_bytes_ += 3 * n;
  if (!rect_.pass_through) {
    SWBA_RETURN_IF_ERROR(remap_left_.Init(rect_.model, rect_.R_rect_left, calib.left));
    SWBA_RETURN_IF_ERROR(remap_right_.Init(rect_.model, rect_.R_rect_right, calib.right));
    std::memcpy(left_mask_.data(), remap_left_.valid(), n);
    std::memcpy(right_mask_.data(), remap_right_.valid(), n);
    memory_bytes_ += remap_left_.memory_bytes() + remap_right_.memory_bytes();
  }
  // Border and invalid (black) rectified pixels are never feature positions.
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) {
        left_mask_[static_cast<std::size_t>(y * w + x)] = 0;
        right_mask_[static_cast<std::size_t>(y * w + x)] = 0;
      }
    }
  }
  ErodeMask(&left_mask_, w, h, kBorderPx - 1);
  ErodeMask(&right_mask_, w, h, kStereoHalfWindow + 1);
  grid_cols_ = (w + config.grid_cell_px - 1) / config.grid_cell_px;
  grid_rows_ = (h + config.grid_cell_px - 1) / config.grid_cell_px;
  const std::size_t cells = static_cast<std::size_t>(grid_cols_ * grid_rows_);
  cell_used_.assign(cells, 0);
  cell_cooldown_.assign(cells, 0);
  cell_search_.assign(cells, 0);
  detect_next_cell_ = 0;
  lk_attempt_max_ = 2 * LkCallMaxWork(config.lk, std::min(config.lk.levels, config.pyramid_levels));
  candidates_.assign(cells, Candidate{});
  const int half = std::max(8, config.grid_cell_px / 2);
  const std::size_t half_cells =
      static_cast<std::size_t>(((w + half - 1) / half) * ((h + half - 1) / half));
  reloc_candidates_.assign(half_cells, Candidate{});
  memory_bytes_ += (cells * (3 + sizeof(Candidate)) + half_cells * sizeof(Candidate)) + sizeof(*this);
  // Map tracking: the store, and per grid cell (= per candidate) the search's scratch.
  const std::size_t map_n = static_cast<std::size_t>(config.map_capacity);
  map_store_.assign(map_n, MapEntry{});
  map_point_cand_.assign(map_n, -1);
  map_point_disp_.assign(map_n, 0.0f);
  map_cell_candidate_.assign(cells, -1);
  map_cand_desc_.assign(cells, Descriptor{});
  map_cand_state_.assign(cells, 0);
  map_cand_best_.assign(cells, -1);
  map_cand_dist_.assign(cells, 0);
  map_cand_second_.assign(cells, 0);
  memory_bytes_ += map_n * (sizeof(MapEntry) + sizeof(int) + sizeof(float)) +
                   cells * (sizeof(int) + sizeof(Descriptor) + 1 + sizeof(int) + 2 * sizeof(std::int16_t));
  map_head_ = map_count_ = 0;
  map_T_ = SE3();
  map_T_valid_ = false;
  search_valid_ = false;
  candidate_count_ = 0;
  tracks_[0].clear();
  tracks_[1].clear();
  cur_ = 0;
  next_id_ = 0;
  motion_valid_ = false;
  have_timestamp_ = false;
  motion_dt_ns_ = 0;
  frame_index_ = 0;
  health_ = FrontendHealth{};
  initialised_ = true;
  return Status::Ok();
}

void StereoFrontend::EndTrack(const Track& t) noexcept {
  const std::uint32_t bin = std::min<std::uint32_t>(t.length, FrontendHealth::kTrackLengthBins - 1);
  ++health_.track_length_histogram[bin];
}

void StereoFrontend::Reset() noexcept {
  for (int k = 0; k < 2; ++k) {
    for (const Track& t : tracks_[k]) {
      if (k == cur_) EndTrack(t);
    }
    tracks_[k].clear();
  }
  std::fill(cell_cooldown_.begin(), cell_cooldown_.end(), std::uint8_t{0});
  MapClear();
  map_T_valid_ = false;
  motion_valid_ = false;
  have_timestamp_ = false;
  ++health_.totals.resets;
}

double StereoFrontend::MedianTrackLength(bool include_live) const noexcept {
  std::uint64_t hist[FrontendHealth::kTrackLengthBins];
  std::uint64_t total = 0;
  for (int i = 0; i < FrontendHealth::kTrackLengthBins; ++i) {
    hist[i] = health_.track_length_histogram[i];
  }
  if (include_live) {
    for (const Track& t : tracks_[cur_]) {
      ++hist[std::min<std::uint32_t>(t.length, FrontendHealth::kTrackLengthBins - 1)];
    }
  }
  for (int i = 0; i < FrontendHealth::kTrackLengthBins; ++i) total += hist[i];
  if (total == 0) return 0.0;
  std::uint64_t acc = 0;
  for (int i = 0; i < FrontendHealth::kTrackLengthBins; ++i) {
    acc += hist[i];
    if (2 * acc >= total) return i;
  }
  return FrontendHealth::kTrackLengthBins - 1;
}

Status StereoFrontend::CheckInput(const ImageView& left, const ImageView& right) noexcept {
  const int w = calib_.left.width, h = calib_.left.height;
  if (left.empty() || right.empty() || left.stride < left.width || right.stride < right.width) {
    ++health_.totals.bad_size;
    return Status(StatusCode::kInvalidArgument, "empty image or stride < width", "image");
  }
  if (left.width != right.width || left.height != right.height) {
    ++health_.totals.bad_size;
    return Status(StatusCode::kInvalidArgument, "left and right image sizes differ", "image");
  }
  if (left.width != w || left.height != h) {
    ++health_.totals.bad_size;
    return Status(StatusCode::kInvalidArgument, "image size differs from the calibration",
                  "image");
  }
  return Status::Ok();
}

Status StereoFrontend::CheckContent(const ImageView& left, const ImageView& right) noexcept {
  // A sparse sample (every 8th pixel of every 8th row: 5640 of 752x480) decides whether an
  // image carries anything to track, before any work is spent on it. Flat: a black,
  // saturated or uniform frame has (almost) no variance. Clipped: an over- or under-exposed
  // frame whose few unclipped pixels (a bright window's frame, noise) give it some variance
  // but no trackable area. Both would only feed garbage to the tracker and cost the tracks.
  constexpr int kStride = 8;
  constexpr int kClipGrey = 4;  // within this many grey levels of 0 or 255: clipped
  const ImageView views[2] = {left, right};
  for (const ImageView& img : views) {
    std::int64_t sum = 0, sum_sq = 0, count = 0, clipped = 0;
    for (int y = 0; y < img.height; y += kStride) {
      const std::uint8_t* r = img.Row(y);
      for (int x = 0; x < img.width; x += kStride) {
        const int p = r[x];
        sum += p;
        sum_sq += p * p;
        clipped += (p <= kClipGrey || p >= 255 - kClipGrey) ? 1 : 0;
        ++count;
      }
    }
    const double mean = static_cast<double>(sum) / static_cast<double>(count);
    const double var = static_cast<double>(sum_sq) / static_cast<double>(count) - mean * mean;
    if (!(var >= static_cast<double>(config_.min_contrast * config_.min_contrast))) {
      ++health_.totals.bad_contrast;
      ++health_.totals.uninformative;
      return Status(StatusCode::kDataLoss,
                    "uninformative image (no contrast: black, saturated or uniform); tracks kept", "image");
    }
    if (static_cast<double>(clipped) > static_cast<double>(config_.max_clipped_fraction) * static_cast<double>(count)) {
      ++health_.totals.clipped;
      ++health_.totals.uninformative;
      return Status(StatusCode::kDataLoss,
                    "uninformative image (mostly clipped: under- or over-exposed); tracks kept", "image");
    }
  }
  return Status::Ok();
}

bool StereoFrontend::LeftValid(float u, float v) const noexcept {
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  const int w = rect_.model.width, h = rect_.model.height;
  if (x < 0 || y < 0 || x >= w || y >= h) return false;
  return left_mask_[static_cast<std::size_t>(y * w + x)] != 0;
}

bool StereoFrontend::RightValid(float u, float v) const noexcept {
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  const int w = rect_.model.width, h = rect_.model.height;
  if (x < 0 || y < 0 || x >= w || y >= h) return false;
  return right_mask_[static_cast<std::size_t>(y * w + x)] != 0;
}

Status StereoFrontend::ProcessFrame(const ImageView& left, const ImageView& right,
                                    std::int64_t timestamp_ns, FrameObservations* out) noexcept {
  ++health_.totals.frames_in;
  out->observations.clear();
  out->motion_valid = false;
  out->timestamp_ns = timestamp_ns;
  out->frame_index = frame_index_++;
  health_.last = FrameStats{};
  if (!initialised_) {
    ++health_.totals.not_initialised;
    return Status(StatusCode::kFailedPrecondition, "ProcessFrame before a successful Init");
  }
  const Status input = CheckInput(left, right);
  if (!input.ok()) {
    Reset();
    return input;
  }
  // Nothing of the state changes on an uninformative frame: the tracks, the previous
  // pyramid, the motion and the last timestamp stay, so the next good frame is tracked
  // from the last good one with the prior scaled by the interval ratio (two periods).
  const Status content = CheckContent(left, right);
  if (!content.ok()) return content;
  const std::int64_t t0 = Now();
  lk_capped_ = zncc_capped_ = ransac_capped_ = false;
  // The previous frame's buffers become "prev"; this frame writes the other set.
  cur_ = 1 - cur_;
  tracks_[cur_].clear();
  const MutableImageView& l0 = pyr_[cur_].Level(0);
  if (rect_.pass_through) {
    for (int y = 0; y < l0.height; ++y) {
      std::memcpy(l0.Row(y), left.Row(y), static_cast<std::size_t>(l0.width));
      std::memcpy(right_view_.Row(y), right.Row(y), static_cast<std::size_t>(l0.width));
    }
  } else {
    remap_left_.Apply(left, l0);
    remap_right_.Apply(right, right_view_);
  }
  const std::int64_t t1 = Now();
  pyr_[cur_].Build();
  const std::int64_t t2 = Now();
  // The constant-velocity prior scaled to this frame's interval: a dropped frame means
  // twice the motion the last interval measured. Without usable timestamps: ratio 1.
  const std::int64_t dt_ns = timestamp_ns - last_timestamp_ns_;
  interval_ratio_ = 1.0f;
  if (have_timestamp_ && motion_dt_ns_ > 0 && dt_ns > 0) {
    interval_ratio_ = std::clamp(static_cast<float>(static_cast<double>(dt_ns) / static_cast<double>(motion_dt_ns_)),
                                 0.25f, 4.0f);
  }
  pred_R_ = motion_R_;
  pred_t_ = motion_t_;
  if (motion_valid_ && interval_ratio_ != 1.0f) {
    const SE3 T = SE3::Exp(static_cast<double>(interval_ratio_) * SE3(SO3::FromMatrix(motion_R_), motion_t_).Log());
    pred_R_ = T.rotation().Matrix();
    pred_t_ = T.translation();
  }
  // Map tracking predicts with the prior unless the tracking measures a better motion.
  search_R_ = pred_R_;
  search_t_ = pred_t_;
  search_valid_ = motion_valid_ && map_T_valid_;
  TrackPrevious();
  const std::int64_t t3 = Now();
  DetectNew();
  const std::int64_t t4 = Now();
  MatchStereo();
  const std::int64_t t5 = Now();
  RejectOutliers();
  out->motion_valid = motion_valid_ && have_timestamp_;
  out->motion_from_ns = last_timestamp_ns_;
  out->motion_R = motion_R_;
  out->motion_t = motion_t_;
  motion_dt_ns_ = have_timestamp_ ? dt_ns : 0;
  last_timestamp_ns_ = timestamp_ns;
  have_timestamp_ = true;
  const std::int64_t t6 = Now();

  for (const Track& t : tracks_[cur_]) {
    StereoObservation o;
    o.track_id = t.id;
    o.u_left = static_cast<double>(t.u);
    o.v_left = static_cast<double>(t.v);
    o.u_right = std::isfinite(t.disparity) ? static_cast<double>(t.u) - static_cast<double>(t.disparity)
                                           : static_cast<double>(NAN);
    if (o.stereo()) {
      ++health_.last.stereo;
    } else {
      ++health_.last.mono;
    }
    (void)out->observations.push_back(o);  // tracks_ has the same capacity
  }
  health_.last.output = static_cast<int>(out->observations.size());
  health_.totals.stereo_matched += static_cast<std::uint64_t>(health_.last.stereo);
  health_.totals.mono += static_cast<std::uint64_t>(health_.last.mono);
  ++health_.totals.frames_ok;
  FinishCaps();
  const std::int64_t t7 = Now();
  StageTimes& st = health_.last.times;
  st.rectify_ns = t1 - t0;
  st.pyramid_ns = t2 - t1;
  st.track_ns = t3 - t2;
  st.detect_ns = t4 - t3;
  st.match_ns = t5 - t4;
  st.reject_ns = t6 - t5;
  st.total_ns = t7 - t0;
  return Status::Ok();
}

void StereoFrontend::KeepUnverified(const Mat3& R, const Vec3& t) noexcept {
  // No motion to verify the tracks by: re-found tracks are kept only when verified, so
  // they end; the others stay, counted as unverified.
  VectorRef<Track>& tracks = tracks_[cur_];
  ++health_.totals.ransac_skipped;
  std::size_t w = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (tracks[i].refound) {
      ++health_.totals.map_rejected;
      EndTrack(tracks[i]);
      continue;
    }
    health_.totals.unverified += tracks[i].fresh ? 0u : 1u;
    if (w != i) tracks[w] = tracks[i];
    ++w;
  }
  while (tracks.size() > w) tracks.pop_back();
  MapAdvance(false, R, t);
}

void StereoFrontend::RejectOutliers() noexcept {
  const StereoPinhole& cam = rect_.model;
  StaticVector<PointPair, kMaxFeatures> pairs;
  Vec3 dst[kMaxFeatures];
  int pair_track[kMaxFeatures];
  VectorRef<Track>& tracks = tracks_[cur_];
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Track& t = tracks[i];
    if (t.fresh || t.refound || !std::isfinite(t.prev_disparity) || !std::isfinite(t.disparity)) continue;
    bool ok_prev = false, ok_cur = false;
    const Vec3 p_prev = Triangulate(cam, t.prev_u, t.prev_v, t.prev_disparity, &ok_prev);
    const Vec3 p_cur = Triangulate(cam, t.u, t.v, t.disparity, &ok_cur);
    if (!ok_prev || !ok_cur) continue;
    PointPair pp;
    pp.p_prev = p_prev;
    pp.uvu_cur = Vec3(static_cast<double>(t.u), static_cast<double>(t.v),
                      static_cast<double>(t.u) - static_cast<double>(t.disparity));
    dst[pairs.size()] = p_cur;
    pair_track[pairs.size()] = static_cast<int>(i);
    (void)pairs.push_back(pp);
  }
  health_.last.ransac_pairs = static_cast<int>(pairs.size());
  bool inlier[kMaxFeatures];
  // The last fit of the frame: whatever the motion passes left of the RANSAC cap.
  const int grant = RansacGrant(0);
  RansacResult res;
  if (grant > 0) {
    res = RansacRigid(cam, pairs, dst, config_.ransac_threshold_px,
                      0x2545f491u ^ static_cast<std::uint32_t>(frame_index_), inlier, grant);
    health_.last.ransac_iterations += res.iterations;
  } else {
    for (std::size_t k = 0; k < pairs.size(); ++k) inlier[k] = false;
  }
  motion_valid_ = res.ok;
  if (res.ok) {
    motion_R_ = res.R;
    motion_t_ = res.t;
  }
  if (!res.ok) {
    KeepUnverified(res.R, res.t);
    return;
  }
  ++health_.totals.ransac_runs;
  health_.last.ransac_inliers = res.inliers;
  bool reject[kMaxFeatures] = {};
  bool checked[kMaxFeatures] = {};
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    checked[pair_track[k]] = true;
    if (!inlier[k]) {
      reject[pair_track[k]] = true;
      ++health_.totals.ransac_rejected;
    }
  }
  // Tracks outside the RANSAC set are checked against its motion: a previous 3D point
  // by left reprojection, a mono-to-mono track by its Sampson epipolar distance.
  const Mat3 E = Hat(res.t) * res.R;  // x_cur^T E x_prev = 0 (normalised coordinates)
  const bool epipolar = res.t.norm() >= config_.epipolar_min_translation_m;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const Track& t = tracks[i];
    if (t.fresh || checked[i]) continue;
    if (t.refound) {
      if (!MapVerify(t, res.R, res.t)) {
        reject[i] = true;
        ++health_.totals.map_rejected;
      }
      continue;
    }
    if (std::isfinite(t.prev_disparity)) {
      bool ok = false;
      const Vec3 p = Triangulate(cam, t.prev_u, t.prev_v, t.prev_disparity, &ok);
      Vec3 uvu;
      if (ok && cam.Project(res.R * p + res.t, &uvu).ok()) {
        const double e = std::max(std::fabs(uvu.x() - static_cast<double>(t.u)),
                                  std::fabs(uvu.y() - static_cast<double>(t.v)));
        if (e >= config_.ransac_threshold_px) {
          reject[i] = true;
          ++health_.totals.reprojection_rejected;
        }
        continue;
      }
    }
    if (!epipolar) {
      ++health_.totals.unverified;
      continue;
    }
    const Vec3 x1((static_cast<double>(t.prev_u) - cam.cx) / cam.fx,
                  (static_cast<double>(t.prev_v) - cam.cy) / cam.fy, 1.0);
    const Vec3 x2((static_cast<double>(t.u) - cam.cx) / cam.fx,
                  (static_cast<double>(t.v) - cam.cy) / cam.fy, 1.0);
    const Vec3 ex1 = E * x1, etx2 = E.transpose() * x2;
    const double num = x2.dot(ex1);
    const double den = ex1.x() * ex1.x() + ex1.y() * ex1.y() + etx2.x() * etx2.x() +
                       etx2.y() * etx2.y();
    const double sampson_px = den > 0.0 ? std::fabs(num) / std::sqrt(den) * cam.fx : 0.0;
    if (sampson_px >= config_.ransac_threshold_px) {
      reject[i] = true;
      ++health_.totals.epipolar_rejected;
    }
  }
  std::size_t w = 0;
  int rejected = 0;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    Track& t = tracks[i];
    if (reject[i]) {
      // A rejected track's previous observation was verified: kept for map tracking.
      if (!t.refound) MapStore(t.id, t.prev_u, t.prev_v, t.prev_disparity, t.length - 1);
      EndTrack(t);
      ++rejected;
      continue;
    }
    if (t.refound) {
      ++health_.totals.map_refound;
      ++health_.last.map_refound;
    }
    if (w != i) tracks[w] = tracks[i];
    ++w;
  }
  while (tracks.size() > w) tracks.pop_back();
  health_.last.rejected = rejected;
  MapAdvance(true, res.R, res.t);
}

}  // namespace swba::frontend
