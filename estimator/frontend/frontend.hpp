// StereoFrontend: turns a stereo pair of 8-bit grey images into FrameObservations.
//
//   raw pair -> rectify (remap tables, or pass-through) -> left pyramid
//            -> track previous features (pyramidal IC-LK + forward-backward check) from
//               where the motion prior puts them at their depth, the template at the
//               predicted scale; re-predicted from the measured motion when many fail
//            -> detect new corners in empty grid cells (FAST-9 or Shi-Tomasi, NMS, sub-pixel)
//            -> map tracking: recently lost tracks, projected by the motion, matched to those
//               corners by descriptor; a match continues the old track id
//            -> stereo match every feature along its rectified row (ZNCC, ratio, left-right;
//               a tracked one around its previous and its predicted disparity)
//            -> RANSAC on 3D-3D stereo correspondences (+ epipolar check of mono tracks)
//            -> FrameObservations (stable track ids, rectified uL, vL, uR or NaN)
//
// Every buffer is allocated in Init from the image size and the capacities; ProcessFrame
// never touches the heap (tests prove it with the allocation guard over all real frames).
// No OS clock in this layer: per-stage timing uses a NowNs callback injected at Init.
// See docs/frontend.md.
#pragma once

#include <cstdint>
#include <limits>
#include <vector>

#include "common/image_view.hpp"
#include "common/static_vector.hpp"
#include "common/status.hpp"
#include "estimator/camera/calibration.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/core/observation.hpp"
#include "estimator/frontend/brief.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "estimator/frontend/lk_tracker.hpp"
#include "estimator/frontend/rectifier.hpp"
#include "estimator/frontend/stereo_matcher.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba::frontend {

// A monotonic clock [ns]; null disables the timing counters.
using NowNsFn = std::int64_t (*)() noexcept;

enum class DetectorKind : std::uint8_t { kFast, kShiTomasi };

struct FrontendConfig {
  DetectorKind detector = DetectorKind::kFast;
  int grid_cell_px = 32;           // one feature per cell at most [px]
  int fast_threshold = 12;         // FAST-9 intensity threshold [grey]
  float shi_tomasi_min = 40.0f;    // Shi-Tomasi min eigenvalue threshold [grey^2]
  // An empty cell where no corner passed is not searched again for this many frames
  // (untextured walls and floor stay empty; saves most of the steady-state detection).
  int empty_cell_cooldown_frames = 3;
  // 752x480 -> 94x60. LK converges from about +-3 px at the coarsest level, i.e. +-24 px
  // at level 0 with 4 levels (+-12 px with 3): the onset of a 1.25 rad/s turn at 20 Hz is
  // a 29 px jump the constant-velocity prior does not predict (docs/frontend.md).
  int pyramid_levels = 4;
  LkParams lk;
  float fb_max_px = 0.5f;          // forward-backward round trip tolerance [px]
  // Rescue: when more than this fraction of the previous frame's tracks fail (the motion
  // prior was wrong: a sudden rotation, a dropped frame at the start of a turn), the whole
  // image's shift is measured on the coarsest level and the failed tracks are retried
  // from it. 0 disables.
  float rescue_failed_fraction = 0.25f;
  int rescue_min_failed = 10;      // ... and at least this many failed
  int rescue_max_shift_px = 96;    // searched range at level 0 [px] (<= 16 at the top level)
  // Large motion (docs/frontend.md, "Temporal tracking"):
  bool reprediction = true;         // on the rescue's trigger, re-predict the failed tracks first
  bool predicted_scale = true;      // LK template at the predicted scale z / z', in [0.5, 2]
  bool predicted_disparity = true;  // tracked stereo search also spans the predicted disparity
  int mono_depth_radius_px = 96;    // mono: nearest stereo depth within this [px], 0..4096; 0 off
  bool relocalisation = true;         // then measure the motion by descriptor matching
  int relocalisation_min_inliers = 12;  // RANSAC inliers that accept its motion, 6..300
  // Map tracking (docs/frontend.md, "Map tracking"): lost, well-triangulated tracks are kept
  // with a descriptor and their 3D point; a new frame's corner that matches one near where
  // it projects continues the old track id (the window's landmark) instead of a new one.
  int map_capacity = 1024;         // lost tracks kept, the oldest evicted when full [tracks], 0..4096; 0 off
  int map_search_radius_px = 24;   // search radius around a kept point's projection [px], 2..128
  // Anchored refinement (docs/frontend.md, "Anchored refinement"): a tracked point is refined
  // on level 0 against the template of the frame its anchor was taken in, so that the
  // frame-to-frame errors of the chained LK do not add up along the track.
  bool anchor_refinement = true;
  StereoParams stereo;
  double ransac_threshold_px = 2.0;  // max reprojection error of an inlier [px]
  double epipolar_min_translation_m = 0.02;  // below this the epipolar check is skipped [m]
  // Uninformative images (a covered lens, a black or saturated exposure, a blank view)
  // are recognised before tracking from a sparse sample (every 8th pixel of every 8th
  // row): the frame is skipped with the tracks and the reference image kept, so the next
  // good frame tracks against the last good one (docs/frontend.md, "Uninformative frames").
  float min_contrast = 3.0f;          // std dev of the sample below this: flat [grey]
  float max_clipped_fraction = 0.9f;  // samples within 4 grey of 0 or 255 above this: clipped
  // Per-frame work caps (docs/frontend.md, "Work caps"): the most work one frame may do,
  // whatever the input; a stage that reaches its cap degrades in the documented order and
  // counts it (FrontendCounters::*_cap_*). The defaults bind on no recorded sequence.
  int max_tracks = 300;               // tracks per frame, new features fill up to it, 1..300
  int max_lk_iterations = 40000;      // LK iterations per frame, all passes (+1 per level template), 88..1000000
  int max_detect_cells = 4096;        // grid cells FAST searches per frame, 1..4096
  int max_zncc_evaluations = 65536;   // stereo ZNCC window evaluations per frame (both directions), 1024..1000000
  int max_ransac_iterations = 192;    // RANSAC hypotheses per frame over its up to 3 fits, 16..192
  int max_map_searches = 1024;        // kept lost tracks projected and searched per frame, newest first, 1..4096
  NowNsFn now_ns = nullptr;
};

struct StageTimes {  // [ns] of the last frame; 0 without a clock
  std::int64_t rectify_ns = 0, pyramid_ns = 0, track_ns = 0, detect_ns = 0, match_ns = 0,
               reject_ns = 0, total_ns = 0;
};

struct FrontendCounters {  // running totals since Init
  std::uint64_t frames_in = 0, frames_ok = 0;
  std::uint64_t bad_size = 0, not_initialised = 0, resets = 0;
  std::uint64_t uninformative = 0;     // frames skipped (tracks kept): one of the two below
  std::uint64_t bad_contrast = 0;      // ... an image's sampled std dev < min_contrast
  std::uint64_t clipped = 0;           // ... an image's clipped fraction > max_clipped_fraction
  std::uint64_t detected = 0, detect_cap_drops = 0, nms_suppressed = 0;
  std::uint64_t tracked = 0, lk_out_of_image = 0, lk_low_texture = 0, lk_diverged = 0,
                fb_rejected = 0, left_valid_area = 0, motion_prior_used = 0;
  std::uint64_t rescue_runs = 0;       // frames whose failed tracks were retried from the image shift
  std::uint64_t rescue_no_shift = 0;   // ... where no distinct shift was found
  std::uint64_t rescue_recovered = 0;  // tracks the retry recovered
  std::uint64_t reprediction_runs = 0;       // frames whose failed tracks were re-predicted
  std::uint64_t reprediction_no_motion = 0;  // ... where the tracked ones gave no motion
  std::uint64_t reprediction_recovered = 0;  // tracks the re-prediction recovered
  std::uint64_t relocalisation_runs = 0;       // frames whose failed tracks were relocalised
  std::uint64_t relocalisation_matches = 0;    // descriptor matches found, summed over runs
  std::uint64_t relocalisation_no_motion = 0;  // ... runs that measured no motion
  std::uint64_t relocalisation_recovered = 0;  // tracks the relocalised motion recovered
  std::uint64_t scale_predicted = 0;         // guesses with a template scale != 1
  std::uint64_t scale_clamped = 0;     // ... whose scale was clamped to [kLkMinScale, kLkMaxScale]
  std::uint64_t mono_depth_guess = 0;  // mono guesses at a stereo neighbour's depth
  std::uint64_t disparity_predicted = 0;  // stereo searches widened to the predicted disparity
  std::uint64_t anchor_refined = 0;    // tracked points refined against their track's anchor
  std::uint64_t anchor_renewed = 0;    // ... anchors taken again: scale changed, refinement refused
  std::uint64_t stereo_matched = 0, mono = 0, stereo_out_of_range = 0, stereo_low_score = 0,
                stereo_ambiguous = 0, stereo_left_right = 0, stereo_flat = 0,
                stereo_right_invalid = 0;
  std::uint64_t ransac_runs = 0, ransac_skipped = 0, ransac_rejected = 0,
                reprojection_rejected = 0, epipolar_rejected = 0, unverified = 0;
  // Work caps (docs/frontend.md, "Work caps"): frames where a cap bound, and what it cost.
  std::uint64_t tracks_cap_frames = 0;     // new features limited by max_tracks (dropped: detect_cap_drops)
  std::uint64_t lk_cap_frames = 0;         // frames where max_lk_iterations refused an LK attempt
  std::uint64_t lk_cap_retries = 0;        // ... retries not run (zero-motion, re-predicted, relocalised, rescue)
  std::uint64_t lk_cap_dropped = 0;        // ... tracks ended without a first attempt
  std::uint64_t detect_cap_frames = 0;     // frames where max_detect_cells left cells unsearched
  std::uint64_t detect_cap_cells = 0;      // ... cells left for later frames
  std::uint64_t zncc_cap_frames = 0;       // frames where max_zncc_evaluations refused a stereo search
  std::uint64_t zncc_cap_reloc = 0;        // ... relocalisation matches not searched
  std::uint64_t zncc_cap_mono = 0;         // ... features left mono (new ones first)
  std::uint64_t ransac_cap_frames = 0;     // frames where max_ransac_iterations reduced a fit
  std::uint64_t ransac_cap_passes = 0;     // ... motion passes (re-prediction, relocalisation) skipped
  std::uint64_t ransac_cap_reduced = 0;    // ... fits run with fewer than kRansacIterations hypotheses
  // Map tracking (docs/frontend.md, "Map tracking").
  std::uint64_t map_stored = 0;        // lost tracks put into the store
  std::uint64_t map_searched = 0;      // kept tracks projected into a frame and searched
  std::uint64_t map_matched = 0;       // ... whose descriptor matched a corner (re-associated)
  std::uint64_t map_refound = 0;       // ... that the outlier rejection verified: old id observed again
  std::uint64_t map_rejected = 0;      // ... that it refused (or could not verify), the track ended
  std::uint64_t map_evicted = 0;       // kept tracks dropped for room (the store full: oldest first)
  std::uint64_t map_dropped = 0;       // kept tracks dropped because the motion chain broke (or a reset)
  std::uint64_t map_candidate_cap = 0; // searches that met more than kMapMaxCandidates corners
  std::uint64_t map_cap_frames = 0;    // frames where max_map_searches left kept tracks unsearched
  std::uint64_t map_cap_skipped = 0;   // ... kept tracks not searched (the oldest)
  // The most work of one frame since Init, per capped unit (how far below the caps a run stays).
  std::uint64_t lk_iterations_max = 0, detect_cells_max = 0, zncc_evaluations_max = 0,
                ransac_iterations_max = 0;
};

struct FrameStats {  // the last frame
  int detected = 0, tracked = 0, stereo = 0, mono = 0, rejected = 0, output = 0;
  int ransac_pairs = 0, ransac_inliers = 0;
  // The work units the caps count: LK iterations (+1 per level template), FAST grid cells,
  // ZNCC window evaluations, RANSAC hypotheses.
  int lk_iterations = 0, detect_cells = 0, zncc_evaluations = 0, ransac_iterations = 0;
  int map_searches = 0, map_refound = 0;  // map tracking: kept tracks searched, re-found
  StageTimes times;
};

struct FrontendHealth {
  static constexpr int kTrackLengthBins = 128;  // lengths >= 127 frames share the last bin
  FrontendCounters totals;
  FrameStats last;
  std::uint64_t track_length_histogram[kTrackLengthBins] = {};  // ended tracks, by length [frames]
};

// Corners of a new frame that relocalisation matches (the strongest of every half grid cell).
constexpr int kMaxRelocQuery = 1024;
// Map tracking: the corners one kept track's search compares at most (nearest cells first
// is not needed: a 24 px radius on 32 px cells spans at most 3 x 3 cells).
constexpr int kMapMaxCandidates = 16;
// A lost track is kept only when its last observation was stereo with at least this
// disparity [px] and the track had been followed over at least one verified step.
constexpr float kMapMinDisparityPx = 1.0f;

class StereoFrontend {
 public:
  // Computes the rectification, allocates every buffer. The only call that allocates.
  Status Init(const StereoCalibration& calib, const FrontendConfig& config = {}) noexcept;

  // One stereo pair (8-bit grey, the calibration's size). Bad input (wrong size, empty
  // view) returns kInvalidArgument, counts it, drops every track (the next good frame
  // re-detects from scratch). An uninformative image on either side (flat: black,
  // saturated, uniform; or mostly clipped) returns kDataLoss and counts it, keeping every
  // track, the reference image and the motion prior: the next good frame tracks against
  // the last good one with the prior scaled to the longer interval. Either way `out` is
  // left empty with its timestamp and index set.
  Status ProcessFrame(const ImageView& left, const ImageView& right, std::int64_t timestamp_ns,
                      FrameObservations* out) noexcept;

  // Drops all tracks (their lengths go to the histogram).
  void Reset() noexcept;

  // The rectified model the estimator must use, and the rectifying rotations.
  const StereoPinhole& model() const noexcept { return rect_.model; }
  const StereoRectification& rectification() const noexcept { return rect_; }
  const FrontendHealth& health() const noexcept { return health_; }
  // Median length [frames] of the ended tracks, plus the live ones when asked.
  double MedianTrackLength(bool include_live) const noexcept;

  // The last rectified images (valid until the next ProcessFrame).
  ImageView rectified_left() const noexcept { return pyr_[cur_].Level(0).View(); }
  ImageView rectified_right() const noexcept { return right_view_.View(); }
  const ImagePyramid& left_pyramid() const noexcept { return pyr_[cur_]; }

  // Bytes allocated by Init (the memory table of docs/frontend.md).
  std::size_t MemoryBytes() const noexcept { return memory_bytes_; }

 private:
  struct Track {
    std::uint32_t id = 0;
    float u = 0.0f, v = 0.0f;       // rectified left [px]
    float disparity = 0.0f;         // uL - uR [px]; NaN: mono
    float prev_u = 0.0f, prev_v = 0.0f, prev_disparity = 0.0f;
    // The disparity the motion predicted for this frame [px]; NaN: none.
    float pred_disparity = std::numeric_limits<float>::quiet_NaN();
    std::uint32_t length = 1;       // frames observed
    bool fresh = true;              // detected in this frame
    bool matched = false;           // stereo matched in this frame (disparity final)
    // Re-found by map tracking in this frame: prev_* is the kept 3D point projected into the
    // previous frame, not an observation; verified by reprojection, outside the RANSAC set.
    bool refound = false;
    // The template of the frame the anchor was taken in, and the predicted scale since then
    // (the product of the per-frame guesses' scales).
    LkAnchor anchor;
    float anchor_scale = 1.0f;
  };
  // A lost track kept for map tracking (frontend_map.cpp).
  struct MapEntry {
    Descriptor desc;                // BRIEF at its last verified observation
    Vec3 X = Vec3::Zero();          // in the map reference frame [m]
    std::uint32_t id = 0;           // its track id (the window's landmark id)
    bool alive = false;             // false: re-found or dropped (compacted away)
  };
  // Where a previous track is expected in this frame: position [px], its patch's scale
  // (this frame / previous), and its predicted disparity [px] (NaN: none);
  // size_ratio: the predicted scale before the threshold that leaves small ones out of LK
  // (NaN: not predicted).
  struct Guess {
    float u = 0.0f, v = 0.0f, scale = 1.0f;
    float disparity = std::numeric_limits<float>::quiet_NaN();
    float size_ratio = std::numeric_limits<float>::quiet_NaN();
  };
  // kNoBudget: not run, the frame's LK cap could not cover the attempt.
  enum class Attempt : std::uint8_t { kOk, kOutOfImage, kLowTexture, kDiverged, kFbRejected, kNoBudget };
  struct Candidate {
    float score = 0.0f;
    float u = 0.0f, v = 0.0f;
    int cell = 0;
  };

  std::int64_t Now() const noexcept { return config_.now_ns ? config_.now_ns() : 0; }
  Status CheckInput(const ImageView& left, const ImageView& right) noexcept;
  Status CheckContent(const ImageView& left, const ImageView& right) noexcept;
  // Temporal tracking and stereo matching: frontend_track.cpp.
  void TrackPrevious() noexcept;
  void RetryFailed(VectorRef<std::uint16_t>& failed, Attempt* failed_how, Guess* tried) noexcept;
  std::uint64_t Repredict(VectorRef<std::uint16_t>& failed, Attempt* failed_how, Guess* tried,
                          const Mat3& R, const Vec3& t) noexcept;
  // Relocalisation: frontend_relocalise.cpp.
  bool Relocalise(Mat3* R, Vec3* t) noexcept;
  int RelocaliseTrainSet() noexcept;
  int RelocaliseQuerySet() noexcept;
  bool PredictTrack(const Track& p, float disparity, const Mat3& R, const Vec3& t,
                    Guess* g) noexcept;
  float NeighbourDisparity(float u, float v) const noexcept;
  bool GuessFor(const Track& p, const Mat3& R, const Vec3& t, Guess* g) noexcept;
  Attempt TryTrack(const Track& p, const Guess& g, float* u, float* v) noexcept;
  // Work caps (frontend_track.cpp): whether the frame's LK budget covers one more attempt at
  // its worst while keeping `reserve` attempts' worth for later tracks; whether the ZNCC
  // budget covers `evaluations` more beyond `reserve`; the hypotheses a RANSAC fit may use
  // while keeping `reserve` for later fits (0: the fit is not run).
  bool LkAdmit(int reserve) noexcept;
  bool ZnccAdmit(int evaluations, int reserve) noexcept;
  int RansacGrant(int reserve) noexcept;
  void FinishCaps() noexcept;
  void AcceptTrack(const Track& p, float u, float v, float pred_disparity, float size_ratio) noexcept;
  void RefineAnchored(const Track& p, float size_ratio, Track* t) noexcept;
  void FailTrack(const Track& p, Attempt a) noexcept;
  bool MeasureMotion(Mat3* R, Vec3* t) noexcept;
  bool MeasureShift(float* shift_u, float* shift_v) const noexcept;
  void MatchTrack(Track* t) noexcept;
  void MatchStereo() noexcept;
  void DetectNew() noexcept;  // frontend_detect.cpp
  int SelectDetectCells() noexcept;
  void RejectOutliers() noexcept;
  void KeepUnverified(const Mat3& R, const Vec3& t) noexcept;
  void EndTrack(const Track& t) noexcept;
  // Map tracking: frontend_map.cpp.
  void MapStore(std::uint32_t id, float u, float v, float disparity, std::uint32_t length) noexcept;
  int MapSearch(int room) noexcept;
  int MapAccept(int n_search, int room, const SE3& T_prev) noexcept;
  bool MapVerify(const Track& t, const Mat3& R, const Vec3& t_m) const noexcept;
  void MapAdvance(bool motion_ok, const Mat3& R, const Vec3& t) noexcept;
  void MapClear() noexcept;
  void MapCompact() noexcept;
  void SetSearchMotion(const Mat3& R, const Vec3& t) noexcept {
    search_R_ = R;
    search_t_ = t;
    search_valid_ = map_T_valid_;
  }
  float Score(const ImageView& img, int x, int y) const noexcept;
  bool LeftValid(float u, float v) const noexcept;
  bool RightValid(float u, float v) const noexcept;

  bool initialised_ = false;
  FrontendConfig config_;
  StereoCalibration calib_;
  StereoRectification rect_;
  RemapTable remap_left_, remap_right_;
  std::vector<std::uint8_t> left_mask_, right_mask_;  // 1: usable for features (eroded)
  ImagePyramid pyr_[2];
  int cur_ = 0;
  std::vector<std::uint8_t> right_storage_;
  MutableImageView right_view_;
  StaticVector<Track, kMaxFeatures> tracks_[2];
  int grid_cols_ = 0, grid_rows_ = 0;
  std::vector<std::uint8_t> cell_used_;
  std::vector<std::uint8_t> cell_cooldown_;  // frames left before an empty cell is searched
  std::vector<Candidate> candidates_;  // capacity = cells, sized at Init
  int candidate_count_ = 0;
  std::vector<std::uint8_t> cell_search_;  // 1: searched this frame (SelectDetectCells)
  int detect_next_cell_ = 0;  // where a capped detection starts (round robin over frames)
  // This frame's work against the caps and whether each bound (FinishCaps counts them).
  int lk_attempt_max_ = 0;    // one attempt (forward + backward LK call) at its worst
  bool lk_capped_ = false, zncc_capped_ = false, ransac_capped_ = false;
  // The last frame's RANSAC motion (previous -> current rectified left frame) over
  // motion_dt_ns_, the constant-velocity prior that predicts where stereo features move
  // next; scaled to this frame's interval into pred_R_, pred_t_ (a dropped frame doubles it).
  Mat3 motion_R_ = Mat3::Identity();
  Vec3 motion_t_ = Vec3::Zero();  // [m]
  bool motion_valid_ = false;
  std::int64_t motion_dt_ns_ = 0;   // interval the motion was measured over [ns]
  std::int64_t last_timestamp_ns_ = 0;
  bool have_timestamp_ = false;
  float interval_ratio_ = 1.0f;     // this frame's interval / the previous one
  Mat3 pred_R_ = Mat3::Identity();
  Vec3 pred_t_ = Vec3::Zero();      // [m]
  // Relocalisation's descriptors: the previous frame's failed stereo features (train, with
  // their 3D points) and the new frame's corners (query).
  struct RelocalisationBuffers {
    Descriptor train[kMaxFeatures];
    Vec3 train_point[kMaxFeatures];  // previous rectified left frame [m]
    Descriptor query[kMaxRelocQuery];
    float query_u[kMaxRelocQuery], query_v[kMaxRelocQuery];  // [px]
    int match[kMaxRelocQuery];       // query -> train index, -1: none
  };
  RelocalisationBuffers reloc_;
  std::vector<Candidate> reloc_candidates_;  // one per half grid cell, sized at Init
  // Map tracking: the store (a ring, oldest at map_head_), the map reference frame's pose in
  // the last good frame (reference -> rectified left, chained by the RANSAC motions), the
  // motion this frame's search predicts with, and the search's per-corner scratch.
  std::vector<MapEntry> map_store_;
  int map_head_ = 0, map_count_ = 0;
  SE3 map_T_;
  bool map_T_valid_ = false;
  Mat3 search_R_ = Mat3::Identity();
  Vec3 search_t_ = Vec3::Zero();
  bool search_valid_ = false;
  std::vector<int> map_cell_candidate_;      // per grid cell: its candidate, -1: none
  std::vector<Descriptor> map_cand_desc_;    // per candidate
  std::vector<std::uint8_t> map_cand_state_; // 0: not computed, 1: descriptor, 2: none
  std::vector<int> map_cand_best_;           // the kept track nearest in Hamming, -1: none
  std::vector<std::int16_t> map_cand_dist_, map_cand_second_;  // its distance, the next one's
  std::vector<int> map_point_cand_;          // per kept track: its best corner, -1: none
  std::vector<float> map_point_disp_;        // ... its predicted disparity [px]
  std::uint32_t next_id_ = 0;
  std::uint64_t frame_index_ = 0;
  FrontendHealth health_;
  std::size_t memory_bytes_ = 0;
};

}  // namespace swba::frontend
