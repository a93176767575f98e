// The parts of swba_soak that its files share: the rows of the scenario and fault-profile
// tables, the fault classes and the counters that must see them, and the state the hooks
// fill while a segment runs (Segment) and after it (Totals, LegFigures).
//
// swba_soak.cpp holds the tables, plans the legs and runs the segments; soak_hooks.cpp holds
// the hooks App calls on every frame (they run while the heap is forbidden: no stdio, no
// allocation); soak_summary.cpp turns the totals into the criteria, the tables and the JSON
// line.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "drivers/sim/sim_rig.hpp"
#include "estimator/loop/loop_detector.hpp"
#include "firmware_like/app/app.hpp"
#include "loop_truth.hpp"

namespace swba::soak {

struct ScenarioRow {
  const char* name;
  drivers::SimScenario scenario;
  // Scenario time the world covers [s] (0: periodic, any length). A segment plus its
  // kidnapping jump stays inside it (past the end of the road the camera sees nothing).
  double duration_s;
  // Recovery bound enforced after each fault: published frames from the end of the last
  // fault (or of a blind stretch of the scene) to the first good-quality frame.
  std::uint32_t recovery_bound_frames;
  // Whether a kidnapping is injected: a jump in scenario time must move the camera (in
  // standing_still it moves nothing; spin_180 stands still after its second spin).
  bool kidnap;
  // Whether the pool-starved setting must exhaust the landmark pool (a rig standing still
  // sees the same landmarks all along: it never needs more than the pool holds).
  bool can_starve;
};

struct Profile {
  const char* name;
  double drop_side;         // per side and frame (drop_left = drop_right)
  double drop_both;         // per frame
  double missed_pulse;      // per pulse
  double duplicate_buffer;  // per frame
  double black_frame;       // per frame
  double saturated_frame;   // per frame
  double timestamp_jump;    // per frame
  std::int64_t jitter_ns;   // uniform +- on every stamp [ns]
  double nan_frame;         // probability a frame's observations are tampered with
  int nan_max;              // 1..nan_max observations set to NaN/inf on such a frame
  std::uint32_t segment_frames;  // one device loss and one kidnapping per segment
  std::uint32_t starved_landmarks;  // window.max_landmarks on pool-starved segments
};

constexpr std::uint32_t kFaultWindowFrames = 3;  // a loss starting this soon after a fault is its consequence
constexpr std::uint32_t kKidnapFlagFrames = 5;    // a kidnapping must be flagged within this many frames,
// ... unless the estimate followed the jump: over the kidnap frame and the kKidnapFlagFrames
// after it, the estimated relative motion equals the true one within this tolerance (a jump
// of a few decimetres in a slow scene can be tracked, which is no failure).
constexpr double kKidnapFollowM = 0.05, kKidnapFollowFraction = 0.05, kKidnapFollowRad = 0.035;
constexpr std::uint64_t kRssSampleFrame = 1000;
// A frame with fewer observations than this (and no injected fault) is a blind scene (the
// textureless stretch): recovery is counted from the end of the blindness.
constexpr std::uint32_t kBlindObservations = 24;

// ---- Small helpers that never allocate (they run while the heap is forbidden) ---------

void WriteOut(const char* s) noexcept;
// VmRSS and VmHWM [kB] from /proc/self/status, with a stack buffer (no stdio).
bool ReadRss(std::uint64_t* rss_kb, std::uint64_t* hwm_kb) noexcept;

inline std::uint64_t Mix(std::uint64_t x) noexcept {  // splitmix64
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

struct Rng {
  std::uint64_t s;
  std::uint64_t Next() noexcept { return s = Mix(s); }
  double Uniform() noexcept { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  std::uint64_t Below(std::uint64_t n) noexcept { return n == 0 ? 0 : Next() % n; }
};

// ---- Fault classes: what was injected and the counter that must have seen it -----------

enum Class : int {
  kDropLeft, kDropRight, kDropBoth, kMissedTrigger, kDuplicate, kBlack, kSaturated, kTimestampJump, kJitter,
  kVanish, kKidnap, kNonFinite, kPoolStarved, kClassCount
};

struct ClassFigures {
  std::uint64_t injected = 0;
  std::uint64_t expected = 0;  // what the counter must reach
  std::uint64_t seen = 0;      // what it counted
  std::uint64_t recoveries = 0;          // loss episodes this class started or prolonged
  std::uint64_t max_recovery_frames = 0;
};

// ---- Per-segment state, filled by the hooks --------------------------------------------

struct Episode {  // the current run of non-good frames
  bool open = false;
  std::uint64_t start = 0;
  bool fault_related = false;
  int fault_class = -1;
};

// ---- Loop detection over the soak's keyframes (--loops) --------------------------------

// Accepted loops against ground truth (loop_truth.hpp), per leg and in total.
struct LoopFigures {
  std::uint64_t keyframes = 0;  // queried (built, then Detect)
  std::uint64_t refused = 0;    // BuildLoopKeyframe or Detect refused the keyframe (e.g. NaN injected)
  std::uint64_t accepted = 0, true_loops = 0, false_loops = 0;
  std::uint64_t truth_full = 0;  // keyframes whose truth was not kept (store full): their matches count false
  double max_true_err_m = 0.0, max_true_err_deg = 0.0;
};

struct LoopTruthRecord {
  std::uint64_t id = 0;
  SE3 gt_rect;              // true world_from_camera, rectified left camera
  drivers::RigPose gt_rig;  // the rig's true pose (what SimWorld::Observe takes)
};

struct FalseLoopRecord {  // printed after the segment
  std::uint64_t query_id = 0, match_id = 0;
  int inliers = 0, cells = 0;
  double err_m = 0.0, err_deg = 0.0, overlap = 0.0;
};

// Everything the loop check needs, allocated before the first segment: one LoopDetector,
// re-initialised before each segment's Arm (a fresh App starts with an empty database),
// the keyframe buffer, the truth of the stored keyframes (capacity reserved), and the
// world points seen from two true poses (the overlap of an accepted loop).
struct LoopCheck {
  loop::LoopDetector detector;
  loop_truth::Gate gate;
  loop::LoopKeyframe kf;
  std::vector<LoopTruthRecord> truth;
  StaticVector<drivers::GtObservation, drivers::SimWorld::kMaxLandmarks> seen;
  std::uint32_t ids_query[drivers::SimWorld::kMaxLandmarks];
  std::uint32_t ids_match[drivers::SimWorld::kMaxLandmarks];
  std::uint64_t next_id = 0;
  static constexpr int kMaxFalseLogged = 8;
  FalseLoopRecord false_log[kMaxFalseLogged];
  int false_logged = 0;  // this segment
};

struct Totals;
struct LegFigures;

struct Segment {
  // Set up by the driver loop.
  const ScenarioRow* scenario = nullptr;
  const Profile* profile = nullptr;
  Totals* totals = nullptr;
  LegFigures* leg = nullptr;
  Rng rng{1};
  bool nan_enabled = true;
  // Hook state.
  std::uint64_t frame = 0;  // published frames in this segment
  drivers::SimFaultCounters last_inj{};
  std::uint64_t last_device_lost = 0, last_dropped_late = 0;
  std::uint64_t tampered = 0, tampered_frame = 0;  // tampered observations (total, this frame)
  std::int64_t last_fault_frame = -1000000;
  int last_fault_class = -1;
  Episode ep;
  std::int64_t kidnap_frame = -1;
  bool kidnap_flagged = false;
  std::uint64_t kidnaps_flagged = 0, kidnaps_followed = 0;
  SE3 prev_est, prev_truth, kidnap_est0, kidnap_truth0;  // the frame before the kidnapping
  bool have_prev = false, have_kidnap0 = false;
  std::uint64_t open_at_end = 0;
};

struct LegFigures {
  std::string name;
  std::uint64_t frames = 0, segments = 0, keyframes = 0, degraded = 0, reinit = 0, dropped_late = 0;
  std::uint64_t deadline_misses = 0, fe_errors = 0, timeouts = 0, evicted = 0;
  std::uint64_t max_recovery = 0, scene_losses = 0, max_scene_loss = 0;
  std::uint64_t rss_end_kb = 0;
  double ms_max = 0.0;
  LoopFigures loops;
};

struct Totals {
  bool trace_kidnap = false, trace_all = false;  // SWBA_SOAK_TRACE_KIDNAP, SWBA_SOAK_TRACE_ALL
  std::uint64_t frames = 0;  // published, all segments
  std::uint64_t nan_frames = 0, nan_pose = 0, nan_state_values = 0;
  std::uint64_t allocs_after_init = 0, violations = 0;
  std::uint64_t kidnaps_flagged = 0, kidnaps_followed = 0;
  std::uint64_t rss_1000 = 0, hwm_1000 = 0, rss_end = 0, hwm_end = 0;
  std::uint64_t deadline_misses = 0, misses_near_fault = 0, misses_clean = 0;
  std::uint64_t dropped_late = 0, late_unattributed = 0;
  std::uint64_t corrections = 0;            // loop_closure: corrections applied
  std::uint64_t correction_waits_late = 0;  // ... waits for the thread that ran out (timing reached the output)
  std::uint64_t correction_late = 0;        // ... corrections applied after their due frame
  std::uint64_t recovery_violations = 0, max_recovery = 0;
  std::uint64_t max_fault_loss = 0;  // the longest loss episode a fault started [frames]
  std::uint64_t scene_losses = 0, max_scene_loss = 0;
  std::uint64_t open_at_end = 0;
  ClassFigures cls[kClassCount];
  std::uint64_t planned_frames = 0, segments = 0, segments_locked = 0;
  std::uint64_t evicted_starved = 0, keyframes_starved = 0, evicted_normal = 0, keyframes_normal = 0;
  char progress[256] = {};
  bool quiet = false;
  std::vector<LegFigures> legs;
  LoopCheck* loop_check = nullptr;  // --loops; null: no loop detection
  LoopFigures loops;
};

// One scenario x profile pair of the run and its share of the frames.
struct Leg {
  const ScenarioRow* scenario;
  const Profile* profile;
  std::uint64_t frames, segments;
  std::uint64_t table_index;  // the leg's place in the full table: seeds a segment, so a selection reproduces it
};

// The board is `sim`: its camera is the simulated rig's (the only way to read what it injected).
inline const drivers::SimStereoCamera& SimCamera(app::App& app) noexcept {
  return static_cast<const drivers::SimStereoCamera&>(app.board().camera());
}

// Observation hook: NaN/inf into a few observations of some frames.
void TamperHook(void* ctx, FrameObservations* obs);
// Frame hook: the checks of every published frame (non-finite values, fault events,
// lateness, loss episodes and recovery, memory samples).
void FrameHook(void* ctx, app::App& app, const app::FrameRecord& r);

// The criteria over what ran so far: the JSON object and the failed criteria; `final`:
// print the tables too.
std::pair<std::string, std::vector<std::string>> Summarize(const Totals& t, const std::vector<Leg>& legs, bool final);

}  // namespace swba::soak
