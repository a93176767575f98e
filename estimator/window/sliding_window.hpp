// The sliding-window stereo bundle adjustment estimator.
//
// Per frame (ProcessFrame):
//   1. validate the observations (non-finite, outside the image, duplicate track ids,
//      non-positive disparity -> rejected or demoted to mono, each with a counter);
//   2. predict the pose with the constant-velocity model and track it by a pose-only
//      solve against the window's landmarks; a frame that this leaves degraded or gated is
//      tracked again from the front-end's measured motion; frames with too few inliers fall
//      back to the prediction, flagged degraded; the first frame after a start or a reset
//      has no velocity yet and is tracked without the motion prior;
//   3. decide on a keyframe (tracked ratio, parallax, maximum interval, tracking loss);
//   4. for a keyframe: make room (fixed mode: drop the oldest keyframe; marginalize mode:
//      fold it and its landmarks into the dense prior, except landmarks still tracked, whose
//      observation by it is carried to the oldest keyframe that still sees them), insert it
//      with a motion-model factor to the previous keyframe, attach observations, create
//      landmarks from new stereo matches (evicting by score when the pool is full), solve
//      the window with a deadline, and remove the observations the chi-square gate flags.
// Memory: the landmark pool is a member (fixed capacity); everything else is carved from
// an Arena at Init. Nothing allocates after Init.
// Code: sliding_window.cpp (config, memory, track map, keyframe insertion, the window
// problem and its solve), sliding_window_frame.cpp (ProcessFrame's steps),
// sliding_window_marginalization.cpp (the oldest keyframe leaving the window).
#pragma once

#include <cstdint>

#include "common/pool.hpp"
#include "common/static_vector.hpp"
#include "common/status.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/core/arena.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/core/observation.hpp"
#include "estimator/window/pose_tracker.hpp"

namespace swba {

enum class WindowMode : std::uint8_t {
  kFixed,        // Konolige: the oldest keyframe is held constant and dropped when it leaves
  kMarginalize,  // Sibley: the leaving keyframe is marginalized into a dense prior (FEJ)
};

// The window's parameters, PX4 EKF2 `parameters` style: one line each, the default inline,
// ///< meaning (unit) [the range Validate accepts]. How the defaults were measured is in
// docs/estimator.md; the app's keys for them (window.*, solver.max_iterations), with the
// config reader's own bounds, in docs/configuration.md. "KF": keyframe.
struct WindowConfig {
  WindowMode mode = WindowMode::kMarginalize;    ///< fixed (Konolige) or marginalize (Sibley)
  std::uint32_t max_keyframes = kMaxKeyframes;   ///< keyframes in the window [3, kMaxKeyframes]
  std::uint32_t max_landmarks = kMaxLandmarks;   ///< landmark pool [16, kMaxLandmarks]
  double sigma_px = 1.0;                         ///< reprojection noise (px) (0, inf)
  RobustLoss loss{LossType::kHuber, 1.0};        ///< robust kernel, scale (whitened px) (0, inf)
  double chi2_stereo = 7.815;                    ///< outlier gate, stereo: 95% of chi2(3) (0, inf)
  double chi2_mono = 5.991;                      ///< outlier gate, mono: 95% of chi2(2) (0, inf)
  double min_tracked_ratio = 0.7;                ///< new KF below tracked / obs at last KF [0, 1]
  double min_parallax_px = 20.0;                 ///< ... or above this median motion (px) (0, inf)
  std::uint32_t max_frame_gap = 8;               ///< ... or after this many frames [1, inf)
  std::uint32_t min_tracked = 12;                ///< fewer inliers: degraded [3, kMaxFeatures]
  double min_inlier_fraction = 0.2;              ///< ... or below this x last good frame's [0, 1]
  double max_motion_chi2 = 50.0;                 ///< motion gate (chi2, 6 dof); 0: off [0, inf)
  double min_depth_m = 0.2;                      ///< nearest new stereo point (m) (0, max_depth_m)
  double max_depth_m = 80.0;                     ///< farthest; bounds "near" inliers (m) (min, inf)
  double motion_sigma_t = 0.5;                   ///< motion model sigma, translation (m/s) (0, inf)
  double motion_sigma_r = 0.5;                   ///< motion model sigma, rotation (rad/s) (0, inf)
  double tracking_prior_scale = 1.0;             ///< tracking prior's sigmas x this (0, inf)
  SolverOptions window_solver{};                 ///< window solve; max_iterations [1, 100]
  bool keep_tracked_landmarks = true;            ///< marginalize: keep what the newest KF sees
  bool carry_observations = true;                ///< ... and carry the leaving KF's view of it
  double carry_weight = 0.5;                     ///< carried information x this per move (0, 1]
  double carry_max_depth_m = 30.0;               ///< carry up to this depth (m) (0, inf)
  int tracking_iterations = 10;                  ///< pose-only solve iterations per frame [1, 100]
  double attach_chi2_scale = 4.0;                ///< attach outliers below this x the gate [1, inf)
  bool pose_covariance = false;                  ///< FrameResult::covariance (one more linearization per KF)

  Status Validate() const noexcept;
};

enum class PoseQuality : std::uint8_t {
  kGood,      // tracked or optimized against the map
  kDegraded,  // too few inliers: motion-model prediction (recovering)
  kInitial,   // the first frame
};

struct FrameResult {
  std::int64_t timestamp_ns = 0;
  SE3 T_wc;  // camera (left) to world
  PoseQuality quality = PoseQuality::kInitial;
  bool keyframe = false;
  std::uint32_t tracked = 0;  // inlier observations of existing landmarks
  // The tracked pose against the motion-model prediction: the innovation's chi-square,
  // normalised by the prediction's covariance (the tracking prior) plus the images' (the
  // tracker's information without the prior); 0 when not tracked. The motion gate.
  double motion_chi2 = 0.0;
  Termination termination = Termination::kNotRun;  // of the window solve, on keyframes
  // WindowConfig::pose_covariance: the pose's covariance, over the left perturbation
  // T_cw = Exp(d) T_cw_bar, d = [rho (m); phi (rad)] in camera coordinates, relative to the
  // oldest keyframe (the window's gauge): a keyframe's is its marginal in the window solve,
  // a tracked frame's adds the tracker's to its keyframe's (docs/estimator.md, "The newest
  // pose's covariance"). Not set (has_covariance false) for degraded and initial poses.
  Mat6 covariance = Mat6::Zero();
  bool has_covariance = false;
};

// Health counters, PX4 style: monotonically increasing, read any time.
struct WindowHealth {
  std::uint64_t frames = 0;
  std::uint64_t keyframes = 0;
  std::uint64_t rejected_nonfinite = 0;
  std::uint64_t rejected_out_of_image = 0;
  std::uint64_t rejected_duplicate = 0;
  std::uint64_t demoted_to_mono = 0;        // non-positive disparity: right match dropped
  std::uint64_t landmarks_created = 0;
  std::uint64_t landmarks_not_triangulated = 0;  // outside [min_depth, max_depth] or mono
  std::uint64_t landmarks_evicted = 0;      // pool full: evicted by score
  std::uint64_t landmarks_refused = 0;      // pool full of landmarks this keyframe sees: the
                                            // new one is not created
  std::uint64_t landmarks_marginalized = 0;
  std::uint64_t observations_dropped = 0;   // leaving keyframe's view of a still-tracked landmark
                                            // taken off the landmark (marginalize mode): dropped
                                            // or carried
  std::uint64_t observations_carried = 0;   // ... carried to a keyframe still in the window
                                            // (carry_observations)
  std::uint64_t carried_lost = 0;           // carried information lost: with the observation
                                            // that held it (an outlier), not projecting, or
                                            // beyond carry_max_depth_m
  std::uint64_t landmarks_dropped = 0;      // lost their last keyframe (fixed mode) / no obs
  std::uint64_t outliers_removed = 0;       // window observations flagged by the gate
  std::uint64_t tracking_outliers = 0;
  std::uint64_t tracking_outliers_attached = 0;  // ... attached to a keyframe all the same
                                                 // (below attach_chi2_scale x the gate)
  std::uint64_t degraded_frames = 0;        // fell back to the motion model
  std::uint64_t frontend_motion_frames = 0;  // tracked from the front-end's measured motion
                                             // after the prediction failed; not gated
  std::uint64_t motion_gate_frames = 0;     // flagged degraded: the tracked pose jumped off the
                                            // prediction (max_motion_chi2); pose kept
  std::uint64_t skipped_frames = 0;         // SkipFrame: no image content, prediction only
  std::uint64_t marginalizations = 0;
  std::uint64_t keyframes_dropped = 0;      // fixed mode
  std::uint64_t solver_deadline = 0;
  std::uint64_t solver_iteration_cap = 0;
  std::uint64_t solver_converged = 0;
  std::uint64_t solver_failures = 0;        // numerical failure / no progress / refused
  std::uint64_t prior_psd_repairs = 0;      // negative eigenvalues clamped in the prior
  std::uint64_t reanchors = 0;              // Reanchor calls applied (world frame moved)
};

class SlidingWindowEstimator {
 public:
  static constexpr std::size_t kMaxObservations = kMaxLandmarks * kMaxKeyframes;

  // Bytes of arena Init needs (the solver's and the window's scratch).
  static std::size_t ArenaBytes() noexcept;

  Status Init(const WindowConfig& config, const StereoPinhole& camera, Arena* arena) noexcept;
  // Starts over (tracking lost, kidnapped): the next frame becomes the first keyframe at
  // T_wc. Keeps the memory.
  void Reset(const SE3& T_wc_first) noexcept;

  // One frame. Never fails: bad input is counted and the pose falls back to the motion
  // model. `now`/`deadline_ns` bound the window solve (now == null: no deadline).
  FrameResult ProcessFrame(const FrameObservations& frame, NowFn now = nullptr,
                           void* now_ctx = nullptr, std::int64_t deadline_ns = 0) noexcept;

  // Fuses an external relative-pose measurement (wheel odometry) between the last keyframe
  // and the next one: T_prev_next in camera coordinates, with its square-root information.
  // A frame without usable image content (the front-end found it uninformative: black,
  // saturated, flat): the constant-velocity prediction at its time, flagged degraded and
  // counted in skipped_frames. The state is not touched, so the next frame is predicted
  // and tracked from the last informative one over the longer interval.
  FrameResult SkipFrame(std::int64_t timestamp_ns) noexcept;

  void AddOdometry(const SE3& T_prev_next, const Mat6& sqrt_info) noexcept;

  // Moves the whole state into a new world frame, X_new = G_new_old X_old (a global
  // correction's hand-back): keyframes, landmarks, the prior's linearization points and the
  // motion model, so every cost term and the next frame's prediction are unchanged.
  // kInvalidArgument (state untouched) for a non-finite or non-rigid G.
  Status Reanchor(const SE3& G_new_old) noexcept;

  const WindowHealth& health() const noexcept { return health_; }
  std::uint32_t num_keyframes() const noexcept { return num_kf_; }
  std::uint32_t num_landmarks() const noexcept { return static_cast<std::uint32_t>(pool_.size()); }
  // The track-id map: its size and how many slots hold no landmark (a lookup ends at one).
  static constexpr std::uint32_t track_map_slots() noexcept { return kMapSlots; }
  std::uint32_t track_map_free_slots() const noexcept;
  // Keyframe k (0 = oldest) camera-to-world and its timestamp.
  SE3 KeyframePose(std::uint32_t k) const noexcept { return kf_[k].T_cw.Inverse(); }
  std::int64_t KeyframeTime(std::uint32_t k) const noexcept { return kf_[k].t_ns; }
  std::uint64_t KeyframeFrameIndex(std::uint32_t k) const noexcept { return kf_[k].frame_index; }
  // The marginalization prior (for tests): number of poses and the dense H (6n x 6n).
  std::uint32_t prior_poses() const noexcept { return prior_n_; }
  const double* prior_H() const noexcept { return prior_H_; }
  const double* prior_b() const noexcept { return prior_b_; }
  // Prior pose k's window index and its linearization point (T_cw at the first estimate).
  std::uint32_t prior_pose_index(std::uint32_t k) const noexcept { return prior_index_[k]; }
  const SE3& prior_linearization_point(std::uint32_t k) const noexcept { return prior_T0_[k]; }
  const WindowConfig& config() const noexcept { return cfg_; }
  // The relative pose of window keyframes i != j (0 = oldest), T_i_j = T_wc_i^-1 T_wc_j
  // (camera i from camera j), and its 6x6 information over the tangent of the window's
  // RelativePoseFactor residual Log(T_i_j^-1 T_cw_i T_cw_j^-1): the joint marginal of the
  // two poses in the window (the Schur complement, prior and motion factors in it) carried
  // through the residual's Jacobians and inverted (docs/estimator.md, "The information of
  // a relative pose"). For a pose-graph edge. One linearization and one factorization of
  // the window; no allocation. Errors: an index out of range, or a marginal that is not
  // positive definite.
  Status KeyframeRelativeInformation(std::uint32_t i, std::uint32_t j, SE3* T_i_j, Mat6* information) noexcept;
  // Non-finite numbers in the state: keyframe poses, landmark positions, the frame-to-frame
  // poses of the motion model and the marginalization prior (H, b). 0 in a healthy
  // estimator; the soak checks it after every frame. O(state size), reads only.
  std::uint32_t NonFiniteStateValues() const noexcept;

 private:
  struct Keyframe {
    SE3 T_cw;
    std::int64_t t_ns = 0;
    std::uint64_t frame_index = 0;
    std::uint32_t id = 0;  // stable id (observations refer to it)
    std::uint32_t observations_at_insert = 0;
  };
  struct LandmarkObs {
    std::uint32_t kf_id = 0;
    Vec3 z = Vec3::Zero();
    bool stereo = true;
  };
  struct Landmark {
    std::uint32_t track_id = 0;
    Vec3 X = Vec3::Zero();
    std::uint64_t last_seen_frame = 0;
    StaticVector<LandmarkObs, kMaxKeyframes> obs;
    // Marginalize mode with carry_observations: the observations of keyframes that left,
    // carried into the frame of keyframe `carried.pose` (a keyframe id), the oldest that
    // still sees the landmark.
    CameraPointPrior carried;
  };
  using Handle = Pool<Landmark, kMaxLandmarks>::Handle;

  // Track id -> landmark handle (open addressing, linear probing, backward-shift deletion).
  static constexpr std::uint32_t kMapSlots = 2 * kMaxLandmarks;
  struct MapSlot {
    std::uint32_t key = 0;
    Handle value;
    std::uint8_t state = 0;  // 0 empty, 1 used
  };
  Handle MapFind(std::uint32_t track_id) const noexcept;
  void MapInsert(std::uint32_t track_id, Handle h) noexcept;
  void MapErase(std::uint32_t track_id) noexcept;

  int KeyframeIndex(std::uint32_t kf_id) const noexcept;
  // Two frames since the start or the last reset: the prediction has a velocity.
  bool HaveVelocity() const noexcept;
  SE3 PredictPose(std::int64_t t_ns) const noexcept;
  Mat6 PriorSqrtInfo(double dt_s) const noexcept;
  void RemoveLandmark(Handle h) noexcept;
  Handle AllocateLandmark(std::uint64_t frame_index) noexcept;
  // The oldest keyframe leaves (sliding_window_marginalization.cpp): dropped (fixed mode) or
  // marginalized into the prior, in the steps below.
  void DropOldestKeyframe() noexcept;
  void MarginalizeOldestKeyframe() noexcept;
  struct MarginalizationFrame;  // the first estimates and offsets of one marginalization
  void BeginMarginalization(MarginalizationFrame* mf) noexcept;
  // Keyframe 0's landmark h: kept (its view carried or dropped) or folded into marg_H_/b_.
  void FoldLandmark(const MarginalizationFrame& mf, Handle h, Landmark* lm) noexcept;
  void FoldMotionFactors(const MarginalizationFrame& mf) noexcept;
  void FoldOldPrior(const MarginalizationFrame& mf) noexcept;
  void ReplacePrior(const MarginalizationFrame& mf) noexcept;
  void ShiftOutOldestKeyframe() noexcept;
  // prediction_refuted: the frame was tracked from the front-end's motion, not the prediction.
  void InsertKeyframe(const FrameObservations& f, const SE3& T_cw, std::uint32_t n_valid,
                      bool prediction_refuted) noexcept;
  Termination SolveWindow(NowFn now, void* ctx, std::int64_t deadline_ns) noexcept;
  void BuildProblem() noexcept;
  void CarryObservation(Landmark* lm) noexcept;
  void RemoveOutliers() noexcept;

  // ProcessFrame's steps (sliding_window_frame.cpp, in the order they run). One frame's
  // tracking outcome:
  struct FrameTrack {
    SE3 T_cw;                        // the frame's pose: prediction, tracked or re-tracked
    std::uint32_t n_valid = 0;       // accepted observations (frame_valid_)
    std::uint32_t n_track = 0;       // ... of landmarks in the pool (track_obs_)
    std::uint32_t inliers = 0;       // tracking inliers
    std::uint32_t near_inliers = 0;  // ... nearer than max_depth_m
    double motion_chi2 = 0.0;        // FrameResult::motion_chi2
    bool degraded = false;           // too few inliers: the pose is the prediction
    bool jumped = false;             // the motion gate: the pose is kept, the frame flagged
    bool from_frontend = false;      // tracked from the front-end's motion: the gate restarts
    Mat6 info = Mat6::Zero();        // the tracker's Hessian at the pose (images + its prior)
  };
  std::uint32_t ValidateObservations(const FrameObservations& f) noexcept;
  std::uint32_t GatherTracked(const FrameObservations& f, std::uint32_t n_valid) noexcept;
  void TrackFrame(const FrameObservations& f, const SE3& T_pred_wc, FrameTrack* tk) noexcept;
  bool RetrackFromFrontendMotion(const FrameObservations& f, const SE3& T_pred_wc,
                                 const Mat6& L_pred, const PoseTrackerOptions& po,
                                 FrameTrack* tk) noexcept;
  void ReflagAtPrediction(const SE3& T_pred_wc, FrameTrack* tk) noexcept;
  void MarkAttachments(const FrameTrack& tk) noexcept;
  bool NeedKeyframe(const FrameTrack& tk) const noexcept;
  Termination AddKeyframe(const FrameObservations& f, const FrameTrack& tk, NowFn now,
                          void* now_ctx, std::int64_t deadline_ns) noexcept;
  void UpdateFrameState(std::int64_t t_ns, const SE3& T_wc, bool first, const FrameTrack& tk) noexcept;
  PoseTrackerOptions TrackerOptions() const noexcept;
  std::uint32_t NearInliers(const SE3& T_cw, std::uint32_t n_track) const noexcept;
  bool TooFewInliers(std::uint32_t all, std::uint32_t near) const noexcept;
  bool MotionGated(double chi2) const noexcept;
  // The covariance of the newest keyframe after its window solve (newest_kf_cov_), and a
  // frame's from it and its tracking (FrameResult::covariance).
  void UpdateKeyframeCovariance() noexcept;
  void FrameCovariance(const FrameTrack& tk, FrameResult* res) const noexcept;

  WindowConfig cfg_;
  StereoPinhole cam_;
  Mat6 newest_kf_cov_ = Mat6::Zero();  // FrameResult::covariance of the newest keyframe
  bool newest_kf_cov_valid_ = false;
  bool initialized_ = false;
  WindowHealth health_;

  // Keyframes, oldest first.
  Keyframe kf_[kMaxKeyframes];
  std::uint32_t num_kf_ = 0;
  std::uint32_t next_kf_id_ = 1;
  Pool<Landmark, kMaxLandmarks> pool_;
  MapSlot map_[kMapSlots];

  // Motion-model factors between consecutive keyframes: rel_[k] links kf k-1 -> k.
  RelativePoseFactor rel_[kMaxKeyframes];
  bool rel_valid_[kMaxKeyframes] = {};
  bool have_odometry_ = false;
  RelativePoseFactor pending_odometry_;
  RelativePoseFactor odo_[kMaxKeyframes];
  bool odo_valid_[kMaxKeyframes] = {};

  // Frame-to-frame state for prediction.
  SE3 last_T_wc_, prev_T_wc_;
  std::int64_t last_t_ = 0, prev_t_ = 0;
  std::uint32_t frames_since_kf_ = 0;
  std::uint32_t prev_inliers_ = 0;  // the last good frame's tracking inliers (collapse test)
  std::uint32_t prev_near_inliers_ = 0;  // ... of them nearer than max_depth_m
  double prev_motion_chi2_ = 0.0;   // the last frame's motion_chi2 (0 after a flagged frame)
  std::uint32_t good_run_ = 0;      // good frames in a row (the motion gate needs 2)
  bool have_last_ = false, have_prev_ = false;
  SE3 first_T_wc_;

  // Marginalization prior over keyframes 0..prior_n_-1 (window order), FEJ points.
  std::uint32_t prior_n_ = 0;
  double* prior_H_ = nullptr;   // (6 K)^2
  double* prior_b_ = nullptr;   // 6 K
  SE3 prior_T0_[kMaxKeyframes];
  std::uint32_t prior_index_[kMaxKeyframes];
  double* marg_H_ = nullptr;    // scratch (6 K)^2
  double* marg_b_ = nullptr;    // scratch 6 K

  // The solver and the problem arrays it reads.
  BaSolver solver_;
  SE3 prob_poses_[kMaxKeyframes];
  std::uint8_t prob_fixed_[kMaxKeyframes];
  Vec3* prob_landmarks_ = nullptr;
  Handle* prob_handles_ = nullptr;
  CameraPointPrior* prob_point_ = nullptr;
  BaObservation* prob_obs_ = nullptr;
  std::uint32_t* prob_begin_ = nullptr;
  RelativePoseFactor prob_rel_[2 * kMaxKeyframes];
  BaProblem problem_;

  // Scratch for tracking and the frame being processed.
  TrackingObservation* track_obs_ = nullptr;
  Handle* track_handles_ = nullptr;
  std::uint32_t* frame_valid_ = nullptr;  // indices of valid observations in the frame
  // Per valid observation of the frame: whether a new keyframe takes it.
  static constexpr std::int8_t kNotAttached = -1;      // a tracking outlier
  static constexpr std::int8_t kAttach = 0;            // a tracking inlier, or a new track
  static constexpr std::int8_t kAttachBeyondGate = 1;  // outside the tracker's gate, inside attach_chi2_scale x
  std::int8_t* attach_ = nullptr;
};

}  // namespace swba
