// swba_soak: the soak test. The whole application loop (App with board `sim`, the code
// swba_fw runs) in deterministic virtual-time mode for --frames frames, split into legs over
// every scenario of kScenarios x every fault profile of kProfiles, with seeded, randomized
// faults. Every leg is a series of segments; a segment is one Init -> Arm -> Run -> Shutdown
// of a fresh App (the one-shot faults, device loss and kidnapping, happen once per segment;
// every other segment runs with a starved landmark pool).
//
//   swba_soak [--frames N] [--seed S] [--config FILE] [--scenarios a,b] [--profiles a,b]
//             [--out DIR] [--segment-frames N] [--quiet]
//
// All legs run in this one process, one after the other: memory is measured over the whole
// run, and a crash ends it (a fatal-signal handler prints a JSON line with "crashes": 1 and
// the leg, then the signal kills the process as usual). Checks, all printed, each a reason
// for a non-zero exit when it fails: no NaN/inf in any published pose or in the estimator's
// state after any frame; 0 heap allocations after init in every segment; VmRSS and VmHWM at
// the end within 1% of their values after the first 1000 frames; every injected fault seen by
// its counter; recovery to good tracking within the scenario's bound after each fault;
// frames late in virtual time only right after a fault. Wall-clock deadline misses are
// reported, not judged (see docs/soak.md). Last stdout line: one JSON object.
#include <fcntl.h>
#include <malloc.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "drivers/sim/sim_rig.hpp"
#include "firmware_like/app/app.hpp"
#include "firmware_like/app/config.hpp"

using namespace swba;
using namespace swba::app;

namespace {

// ---- The tables (data: add a row for a new scenario or profile) -----------------------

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
const ScenarioRow kScenarios[] = {
    {"corridor_loop", drivers::SimScenario::kCorridorLoop, 0.0, 60, true, true},
    {"outdoor_drive", drivers::SimScenario::kOutdoorDrive, 60.0, 60, true, true},
    {"aggressive_rotation", drivers::SimScenario::kAggressiveRotation, 0.0, 60, true, true},
    {"pure_rotation", drivers::SimScenario::kPureRotation, 0.0, 60, true, true},
    {"textureless", drivers::SimScenario::kTextureless, 55.0, 60, true, true},
    {"standing_still", drivers::SimScenario::kStandingStill, 0.0, 60, false, false},
    // The courtyard walk reaches the far wall after about 40 s: 30 s keep the view inside.
    {"leave_view", drivers::SimScenario::kLeaveView, 30.0, 60, true, true},
    // Both spins are over by 9 s, then the rig stands still: 20 s segments.
    {"spin_180", drivers::SimScenario::kSpin180, 20.0, 60, false, true},
    {"texture_rich", drivers::SimScenario::kTextureRich, 55.0, 60, true, true},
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
const Profile kProfiles[] = {
    {"realistic", 0.01, 0.002, 0.002, 0.002, 0.002, 0.002, 0.001, 20000, 0.005, 2, 2500, 128},
    {"brutal", 0.20, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 90000, 0.10, 20, 1000, 32},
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

void WriteOut(const char* s) noexcept {
  std::size_t n = std::strlen(s);
  while (n > 0) {
    const ssize_t w = ::write(1, s, n);
    if (w <= 0) return;
    s += w;
    n -= static_cast<std::size_t>(w);
  }
}

// VmRSS and VmHWM [kB] from /proc/self/status, with a stack buffer (no stdio).
bool ReadRss(std::uint64_t* rss_kb, std::uint64_t* hwm_kb) noexcept {
  char buf[4096];
  const int fd = ::open("/proc/self/status", O_RDONLY);
  if (fd < 0) return false;
  const ssize_t n = ::read(fd, buf, sizeof(buf) - 1);
  ::close(fd);
  if (n <= 0) return false;
  buf[n] = '\0';
  auto field = [&buf](const char* key) -> std::uint64_t {
    const char* p = std::strstr(buf, key);
    if (p == nullptr) return 0;
    return std::strtoull(p + std::strlen(key), nullptr, 10);
  };
  *rss_kb = field("VmRSS:");
  *hwm_kb = field("VmHWM:");
  return *rss_kb > 0;
}

std::uint64_t Mix(std::uint64_t x) noexcept {  // splitmix64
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
const char* const kClassNames[kClassCount] = {
    "drop_left", "drop_right", "drop_both", "missed_trigger", "duplicate_buffer", "black_frame",
    "saturated_frame", "timestamp_jump", "stamp_jitter", "device_vanish", "kidnap", "nan_inf_observation", "pool_starved"};
// The counter that must see each class, and what it must reach ("expected"): the sum of
// the injected classes feeding it. Counters shared by two classes can also count
// coincidences (left and right dropped independently in one exposure is a pulse with no
// frame), so a counter must reach its expected value, not equal it.
const char* const kCounterNames[kClassCount] = {
    "sync.left.sequence_gaps >= drop_left + drop_both",
    "sync.right.sequence_gaps >= drop_right + drop_both",
    "sync.dropped_both >= drop_both + missed_trigger",
    "sync.dropped_both >= drop_both + missed_trigger",
    "sync.left.duplicated + sync.right.duplicated",
    "camera.black_frames",
    "camera.saturated_frames",
    "sync.left.unmatched + sync.right.unmatched",
    "unmatched beyond the jumps (must be 0: inside the sync window)",
    "camera.device_lost = loop.device_lost = camera.device_recovered",
    "a degraded frame within 5 frames (loop.degraded), or the jump followed",
    "estimator.rejected_nonfinite (exact)",
    "segments with estimator.landmarks_evicted > 0",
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
};

// The class of the first counter that moved (for attributing a loss episode).
int ChangedClass(const drivers::SimFaultCounters& a, const drivers::SimFaultCounters& b) noexcept {
  if (b.vanished != a.vanished) return kVanish;
  if (b.kidnapped != a.kidnapped) return kKidnap;
  if (b.black != a.black) return kBlack;
  if (b.saturated != a.saturated) return kSaturated;
  if (b.dropped_both != a.dropped_both) return kDropBoth;
  if (b.missed_pulses != a.missed_pulses) return kMissedTrigger;
  if (b.timestamp_jumps != a.timestamp_jumps) return kTimestampJump;
  if (b.duplicated != a.duplicated) return kDuplicate;
  if (b.dropped_left != a.dropped_left) return kDropLeft;
  if (b.dropped_right != a.dropped_right) return kDropRight;
  return -1;
}

// The board is `sim`: its camera is the simulated rig's (the only way to read what it injected).
const drivers::SimStereoCamera& SimCamera(App& app) noexcept {
  return static_cast<const drivers::SimStereoCamera&>(app.board().camera());
}

// Observation hook: NaN/inf into a few observations of some frames.
void TamperHook(void* ctx, FrameObservations* obs) {
  Segment& s = *static_cast<Segment*>(ctx);
  s.tampered_frame = 0;
  if (!s.nan_enabled || obs->observations.empty()) return;
  if (s.rng.Uniform() >= s.profile->nan_frame) return;
  const std::size_t n = obs->observations.size();
  const std::size_t want = 1 + s.rng.Below(static_cast<std::uint64_t>(s.profile->nan_max));
  bool used[kMaxFeatures] = {};
  for (std::size_t k = 0; k < want; ++k) {
    const std::size_t i = static_cast<std::size_t>(s.rng.Below(n));
    if (used[i]) continue;
    used[i] = true;
    StereoObservation& o = obs->observations[i];
    // Each variant is one the estimator must reject (a NaN u_right is the mono convention,
    // not an error, so the right column gets inf only).
    switch (s.rng.Below(5)) {
      case 0: o.u_left = std::numeric_limits<double>::quiet_NaN(); break;
      case 1: o.v_left = std::numeric_limits<double>::infinity(); break;
      case 2: o.u_right = std::numeric_limits<double>::infinity(); break;
      case 3: o.u_left = -std::numeric_limits<double>::infinity(); break;
      default: o.v_left = std::numeric_limits<double>::quiet_NaN(); break;
    }
    ++s.tampered_frame;
  }
  s.tampered += s.tampered_frame;
}

void CloseEpisode(Segment& s, std::uint64_t good_frame) noexcept {
  Totals& t = *s.totals;
  if (!s.ep.open) return;
  s.ep.open = false;
  if (s.ep.fault_related) {
    // Frames from the last fault (its last effect) to the first good one.
    const std::uint64_t rec = good_frame - static_cast<std::uint64_t>(std::max<std::int64_t>(s.last_fault_frame, 0));
    ClassFigures& c = t.cls[s.ep.fault_class >= 0 ? s.ep.fault_class : kDropLeft];
    ++c.recoveries;
    c.max_recovery_frames = std::max(c.max_recovery_frames, rec);
    t.max_recovery = std::max(t.max_recovery, rec);
    t.max_fault_loss = std::max(t.max_fault_loss, good_frame - s.ep.start);
    s.leg->max_recovery = std::max(s.leg->max_recovery, rec);
    if (rec > s.scenario->recovery_bound_frames) ++t.recovery_violations;
  } else {
    const std::uint64_t len = good_frame - s.ep.start;
    ++t.scene_losses;
    ++s.leg->scene_losses;
    t.max_scene_loss = std::max(t.max_scene_loss, len);
    s.leg->max_scene_loss = std::max(s.leg->max_scene_loss, len);
  }
}

void FrameHook(void* ctx, App& app, const FrameRecord& r) {
  Segment& s = *static_cast<Segment*>(ctx);
  Totals& t = *s.totals;
  const std::uint64_t i = s.frame++;
  ++t.frames;

  // 1. Nothing non-finite, ever: the published pose and the estimator's whole state.
  const bool pose_bad = !r.T_wc.Matrix().allFinite();
  const std::uint32_t state_bad = app.estimator().NonFiniteStateValues();
  if (pose_bad) ++t.nan_pose;
  t.nan_state_values += state_bad;
  if (pose_bad || state_bad > 0) ++t.nan_frames;

  // 2. Fault events seen since the previous frame.
  const drivers::SimFaultCounters inj = SimCamera(app).InjectedFaults();
  const LoopHealth& h = app.health();
  int cls = ChangedClass(s.last_inj, inj);
  if (h.device_lost != s.last_device_lost) cls = kVanish;
  if (cls < 0 && s.tampered_frame > 0) cls = kNonFinite;
  if (inj.kidnapped != s.last_inj.kidnapped) {
    s.kidnap_frame = static_cast<std::int64_t>(i);
    s.kidnap_flagged = false;
    s.have_kidnap0 = s.have_prev && r.has_truth;
    s.kidnap_est0 = s.prev_est;
    s.kidnap_truth0 = s.prev_truth;
  }
  if (s.kidnap_frame >= 0 && !s.kidnap_flagged && s.have_kidnap0 &&
      i - static_cast<std::uint64_t>(s.kidnap_frame) == kKidnapFlagFrames && r.quality == FrameQuality::kGood) {
    // Not flagged so far: did the estimate follow the jump?
    const SE3 d_est = s.kidnap_est0.Inverse() * r.T_wc, d_truth = s.kidnap_truth0.Inverse() * r.T_wc_truth;
    const SE3 e = d_truth.Inverse() * d_est;
    const double tol = kKidnapFollowM + kKidnapFollowFraction * d_truth.translation().norm();
    if (e.translation().norm() < tol && e.rotation().Log().norm() < kKidnapFollowRad) {
      s.kidnap_flagged = true;
      ++s.kidnaps_followed;
      ++t.kidnaps_followed;
    }
  }
  if (t.trace_kidnap) {
    const frontend::FrameStats& fl = app.frontend_health().last;
    char line[200];
    std::snprintf(line, sizeof(line), "trace fe: detected %d tracked %d stereo %d rejected %d out %d ransac %d/%d\n",
                  fl.detected, fl.tracked, fl.stereo, fl.rejected, fl.output, fl.ransac_inliers, fl.ransac_pairs);
    if (t.trace_all || (s.kidnap_frame >= 0 && i - static_cast<std::uint64_t>(s.kidnap_frame) <= 8)) WriteOut(line);
  }
  if (t.trace_kidnap && s.kidnap_frame >= 0 && i - static_cast<std::uint64_t>(s.kidnap_frame) <= 8 && s.have_kidnap0) {
    // SWBA_SOAK_TRACE_KIDNAP=1: the frames after a kidnapping, the estimate's motion error.
    const SE3 d_est = s.kidnap_est0.Inverse() * r.T_wc, d_truth = s.kidnap_truth0.Inverse() * r.T_wc_truth;
    const SE3 e = d_truth.Inverse() * d_est;
    char line[256];
    std::snprintf(line, sizeof(line), "trace %.60s: kidnap+%llu quality %d tracked %u obs %u chi2 %.1f  true motion %.3f m  error %.3f m %.3f rad\n",
                  t.progress, static_cast<unsigned long long>(i - static_cast<std::uint64_t>(s.kidnap_frame)),
                  static_cast<int>(r.quality), r.tracked, r.observations, static_cast<double>(r.motion_chi2), d_truth.translation().norm(),
                  e.translation().norm(), e.rotation().Log().norm());
    WriteOut(line);
  }
  if (t.trace_all && s.kidnap_frame < 0 && s.have_prev) {
    char line[160];
    std::snprintf(line, sizeof(line), "trace %.60s: frame %llu quality %d tracked %u obs %u chi2 %.1f\n", t.progress,
                  static_cast<unsigned long long>(i), static_cast<int>(r.quality), r.tracked, r.observations,
                  static_cast<double>(r.motion_chi2));
    WriteOut(line);
  }
  s.prev_est = r.T_wc;
  s.prev_truth = r.T_wc_truth;
  s.have_prev = r.has_truth;
  const bool fault_now = cls >= 0;
  if (fault_now) {
    s.last_fault_frame = static_cast<std::int64_t>(i);
    s.last_fault_class = cls;
  } else if (r.observations < kBlindObservations && s.ep.open && s.ep.fault_related) {
    s.last_fault_frame = static_cast<std::int64_t>(i);  // the fault's loss ran into a blind scene
  }
  s.last_inj = inj;
  s.last_device_lost = h.device_lost;
  const bool near_fault = static_cast<std::int64_t>(i) - s.last_fault_frame <= kFaultWindowFrames;

  // 3. Lateness in virtual time (frames dropped before processing) only right after a fault.
  if (h.dropped_late != s.last_dropped_late) {
    if (!near_fault) t.late_unattributed += h.dropped_late - s.last_dropped_late;
    s.last_dropped_late = h.dropped_late;
  }
  // Wall clock (this host, shared): reported, split by whether a fault was near.
  if (static_cast<double>(r.total_ms) > app.budget_ms()) {
    if (near_fault) ++t.misses_near_fault;
    else ++t.misses_clean;
  }

  // 4. Loss episodes and recovery.
  const bool good = r.quality == FrameQuality::kGood;
  if (!good) {
    if (!s.ep.open) {
      s.ep.open = true;
      s.ep.start = i;
      s.ep.fault_related = near_fault;
      s.ep.fault_class = near_fault ? s.last_fault_class : -1;
    } else if (fault_now && !s.ep.fault_related) {
      // A fault inside a loss the scene started: the scene keeps the episode (its length is
      // the scene's), the fault's recovery is not separable from it.
    }
    if (s.kidnap_frame >= 0 && !s.kidnap_flagged && i - static_cast<std::uint64_t>(s.kidnap_frame) <= kKidnapFlagFrames) {
      s.kidnap_flagged = true;
      ++s.kidnaps_flagged;
      ++t.kidnaps_flagged;
    }
  } else {
    CloseEpisode(s, i);
  }

  // 5. Memory after the first 1000 frames of the run, and at every frame's end (the last
  //    one sampled is the end of the run).
  if (t.frames == kRssSampleFrame) (void)ReadRss(&t.rss_1000, &t.hwm_1000);
  if (t.frames % 1000 == 0) (void)ReadRss(&t.rss_end, &t.hwm_end);
  if (!t.quiet && t.frames % 5000 == 0) {
    char line[512];
    std::snprintf(line, sizeof(line), "soak: %llu/%llu frames  %s  rss %llu kB  hwm %llu kB\n",
                  static_cast<unsigned long long>(t.frames), static_cast<unsigned long long>(t.planned_frames),
                  t.progress, static_cast<unsigned long long>(t.rss_end), static_cast<unsigned long long>(t.hwm_end));
    WriteOut(line);
  }
}

// ---- Crash reporting -------------------------------------------------------------------

char g_crash_line[512] = "{\"crashes\": 1}\n";
void OnFatal(int sig) {
  WriteOut("swba_soak: FATAL SIGNAL during the run\n");
  WriteOut(g_crash_line);
  signal(sig, SIG_DFL);
  raise(sig);
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t b = 0;
  while (b <= s.size()) {
    const std::size_t e = s.find(',', b);
    out.push_back(s.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

bool Selected(const std::vector<std::string>& list, const char* name) {
  if (list.empty()) return true;
  return std::find(list.begin(), list.end(), std::string(name)) != list.end();
}

int Usage() {
  std::fprintf(stderr,
               "usage: swba_soak [--frames N] [--seed S] [--config FILE] [--scenarios a,b] [--profiles a,b]\n"
               "                 [--out DIR] [--segment-frames N] [--no-mlock] [--quiet]\n"
               "  --frames N          total frames over all legs (default 100000)\n"
               "  --seed S            seeds every segment's faults (default 1)\n"
               "  --config FILE       the base config (default config/sim.yaml of the source tree)\n"
               "  --scenarios a,b     subset of the scenario table (default: all)\n"
               "  --profiles a,b      subset of realistic,brutal (default: both)\n"
               "  --segment-frames N  frames per App run (default: the profile's)\n"
               "  --no-mlock          do not lock memory (loop.mlockall: false)\n"
               "  --dynamic-mmap-threshold  leave glibc's mmap threshold dynamic\n");
  return 2;
}

ConfigTree g_tree;  // large: static storage

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t frames = 100000, seed = 1;
  std::uint32_t segment_override = 0;
  std::string config_path = std::string(SWBA_SOURCE_DIR) + "/config/sim.yaml";
  std::string out_dir = "build/soak_out";
  std::vector<std::string> scen_sel, prof_sel;
  bool quiet = false, mlock = true, fixed_mmap_threshold = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--frames" && has) frames = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--seed" && has) seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--config" && has) config_path = argv[++i];
    else if (a == "--scenarios" && has) scen_sel = Split(argv[++i]);
    else if (a == "--profiles" && has) prof_sel = Split(argv[++i]);
    else if (a == "--out" && has) out_dir = argv[++i];
    else if (a == "--segment-frames" && has) segment_override = static_cast<std::uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    else if (a == "--quiet") quiet = true;
    else if (a == "--no-mlock") mlock = false;
    else if (a == "--dynamic-mmap-threshold") fixed_mmap_threshold = false;
    else return Usage();
  }
  // The soak initialises a fresh App per segment, dozens of times in one process (swba_fw
  // does it once). glibc raises its mmap threshold to the size of the first large block
  // freed (the 2.9 MB arena of the first App), so later Inits take their buffers from the
  // brk heap instead of fresh mappings, and the heap's layout and size differ from the first
  // segment's. A fixed threshold (128 KiB, glibc's default) makes every Init map the same.
  if (fixed_mmap_threshold) (void)mallopt(M_MMAP_THRESHOLD, 128 * 1024);
  AppConfig base;
  ConfigError error;
  if (!LoadConfig(config_path.c_str(), &g_tree, &base, &error).ok()) {
    std::fprintf(stderr, "swba_soak: %s\n", error.text);
    return 2;
  }
  base.board = BoardKind::kSim;
  base.loop.deterministic = true;
  base.loop.health_period_s = 0.0;
  base.loop.progress_period_s = 0.0;
  base.output.quiet = true;
  base.output.record_capacity = 0;  // the frame hook sees every frame; nothing to keep
  base.output.write_report = false;
  // As deployed (config/board.yaml): memory locked at Init, so resident memory is what was
  // mapped, not what happened to be touched yet. --no-mlock measures the pageable process.
  base.loop.mlockall = mlock;
  std::snprintf(base.output.directory, sizeof(base.output.directory), "%s", out_dir.c_str());


  struct Leg {
    const ScenarioRow* scenario;
    const Profile* profile;
    std::uint64_t frames, segments;
    std::uint64_t table_index;  // the leg's place in the full table: seeds a segment, so a selection reproduces it
  };
  std::vector<Leg> legs;
  std::uint64_t table_index = 0;
  for (const ScenarioRow& sr : kScenarios) {
    for (const Profile& p : kProfiles) {
      if (Selected(scen_sel, sr.name) && Selected(prof_sel, p.name)) legs.push_back({&sr, &p, 0, 0, table_index});
      ++table_index;
    }
  }
  if (legs.empty() || frames < legs.size()) {
    std::fprintf(stderr, "swba_soak: no legs selected (or fewer frames than legs)\n");
    return 2;
  }
  // Frames per leg, then segments per leg: the profile's length, shorter where the world
  // ends (duration_s minus a margin for the kidnapping jump).
  const double fps = base.fps;
  for (std::size_t li = 0; li < legs.size(); ++li) {
    Leg& leg = legs[li];
    leg.frames = frames / legs.size() + (li < frames % legs.size() ? 1 : 0);
    std::uint64_t seg_len = segment_override > 0 ? segment_override : leg.profile->segment_frames;
    if (leg.scenario->duration_s > 0.0) {
      seg_len = std::min<std::uint64_t>(seg_len, static_cast<std::uint64_t>((leg.scenario->duration_s - 10.0) * fps));
    }
    leg.segments = std::max<std::uint64_t>(1, (leg.frames + seg_len - 1) / seg_len);
  }
  // The run order interleaves the legs segment by segment (each leg advances in proportion),
  // so a run stopped early has still covered every scenario and profile.
  struct Item {
    std::size_t leg;
    std::uint64_t seg;
    double key;
  };
  std::vector<Item> order;
  for (std::size_t li = 0; li < legs.size(); ++li) {
    for (std::uint64_t si = 0; si < legs[li].segments; ++si) {
      order.push_back({li, si, (static_cast<double>(si) + 0.5) / static_cast<double>(legs[li].segments)});
    }
  }
  std::stable_sort(order.begin(), order.end(), [](const Item& a, const Item& b) { return a.key < b.key; });

  struct sigaction sa {};
  sa.sa_handler = OnFatal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGBUS, SIGILL}) sigaction(sig, &sa, nullptr);

  Totals t;
  t.quiet = quiet;
  t.trace_kidnap = std::getenv("SWBA_SOAK_TRACE_KIDNAP") != nullptr;
  t.trace_all = t.trace_kidnap && std::getenv("SWBA_SOAK_TRACE_ALL") != nullptr;
  t.planned_frames = frames;
  t.legs.resize(legs.size());
  for (std::size_t li = 0; li < legs.size(); ++li) {
    t.legs[li].name = std::string(legs[li].scenario->name) + "/" + legs[li].profile->name;
  }
  std::printf("swba_soak: %llu frames over %zu legs, %zu segments (%s, seed %llu), deterministic virtual time\n",
              static_cast<unsigned long long>(frames), legs.size(), order.size(), config_path.c_str(),
              static_cast<unsigned long long>(seed));
  std::fflush(stdout);

  // The criteria over what ran so far; `final`: print the tables too.
  auto summarize = [&](bool final) -> std::pair<std::string, std::vector<std::string>> {
    std::uint64_t faults_injected = 0;
    std::vector<std::string> failures;
    for (int c = 0; c < kClassCount; ++c) {
      if (c != kJitter) faults_injected += t.cls[c].injected;
    }
    // Every injected fault in its counter. Frames in flight when a segment's cameras stop
    // (exposed, not yet delivered) are injected but never reach the sync: up to 2 per
    // segment are allowed for the sync-level classes. The rest must match.
    for (int c = 0; c < kClassCount; ++c) {
      const ClassFigures& f = t.cls[c];
      if (c == kJitter) {
        if (f.seen != 0) failures.push_back("stamp jitter inside the sync window made frames unmatched");
        continue;
      }
      const std::uint64_t slack = c <= kTimestampJump ? 2 * t.segments : 0;
      if (f.seen + slack < f.expected) failures.push_back(std::string(kClassNames[c]) + ": not every injected fault was counted");
    }
    if (t.cls[kNonFinite].seen != t.cls[kNonFinite].expected) failures.push_back("nan_inf_observation: rejected != injected");
    if (t.nan_frames != 0) failures.push_back("NaN/inf in a published pose or in the estimator state");
    if (t.allocs_after_init != 0 || t.violations != 0) failures.push_back("heap allocations after init");
    const bool rss_flat = t.rss_1000 > 0 && static_cast<double>(t.rss_end) <= 1.01 * static_cast<double>(t.rss_1000) &&
                          static_cast<double>(t.hwm_end) <= 1.01 * static_cast<double>(t.hwm_1000);
    if (t.frames >= kRssSampleFrame && !rss_flat) failures.push_back("resident memory grew by more than 1% after frame 1000");
    if (t.recovery_violations != 0) failures.push_back("a recovery took longer than the scenario's bound");
    if (t.late_unattributed != 0) failures.push_back("frames late in virtual time with no fault before them");
    std::uint32_t bound = 0;
    for (const Leg& l : legs) bound = std::max(bound, l.scenario->recovery_bound_frames);
    std::uint64_t legs_done = 0;
    for (std::size_t li = 0; li < legs.size(); ++li) legs_done += t.legs[li].segments == legs[li].segments ? 1u : 0u;

    if (final) {
      std::printf("\nlegs:\n  %-32s %7s %4s %6s %8s %6s %6s %6s %7s %8s %6s %9s %9s\n", "leg", "frames", "segs", "kf",
                  "degraded", "reinit", "fe_err", "late", "misses", "max_rec", "scene", "max_scene", "rss_kB");
      for (const LegFigures& l : t.legs) {
        std::printf("  %-32s %7llu %4llu %6llu %8llu %6llu %6llu %6llu %7llu %8llu %6llu %9llu %9llu\n", l.name.c_str(),
                    static_cast<unsigned long long>(l.frames), static_cast<unsigned long long>(l.segments),
                    static_cast<unsigned long long>(l.keyframes), static_cast<unsigned long long>(l.degraded),
                    static_cast<unsigned long long>(l.reinit), static_cast<unsigned long long>(l.fe_errors),
                    static_cast<unsigned long long>(l.dropped_late), static_cast<unsigned long long>(l.deadline_misses),
                    static_cast<unsigned long long>(l.max_recovery), static_cast<unsigned long long>(l.scene_losses),
                    static_cast<unsigned long long>(l.max_scene_loss), static_cast<unsigned long long>(l.rss_end_kb));
      }
      std::printf("\nfault classes:\n  %-20s %10s %10s %10s %10s %8s  %s\n", "class", "injected", "expected", "seen",
                  "recoveries", "max_rec", "counter");
      for (int c = 0; c < kClassCount; ++c) {
        const ClassFigures& f = t.cls[c];
        std::printf("  %-20s %10llu %10llu %10llu %10llu %8llu  %s\n", kClassNames[c],
                    static_cast<unsigned long long>(f.injected), static_cast<unsigned long long>(f.expected),
                    static_cast<unsigned long long>(f.seen), static_cast<unsigned long long>(f.recoveries),
                    static_cast<unsigned long long>(f.max_recovery_frames), kCounterNames[c]);
      }
      std::printf("pool: %llu landmarks evicted over %llu keyframes in pool-starved segments, %llu over %llu in the others\n",
                  static_cast<unsigned long long>(t.evicted_starved), static_cast<unsigned long long>(t.keyframes_starved),
                  static_cast<unsigned long long>(t.evicted_normal), static_cast<unsigned long long>(t.keyframes_normal));
      std::printf("kidnappings: %llu injected, %llu flagged degraded within %u frames, %llu followed by the estimate\n",
                  static_cast<unsigned long long>(t.cls[kKidnap].injected), static_cast<unsigned long long>(t.kidnaps_flagged),
                  kKidnapFlagFrames, static_cast<unsigned long long>(t.kidnaps_followed));
      std::printf("\nframes %llu (planned %llu), legs %llu/%zu, segments %llu, faults injected %llu (+ jitter on every stamp)\n",
                  static_cast<unsigned long long>(t.frames), static_cast<unsigned long long>(frames),
                  static_cast<unsigned long long>(legs_done), legs.size(), static_cast<unsigned long long>(t.segments),
                  static_cast<unsigned long long>(faults_injected));
      std::printf("non-finite: %llu frames (%llu poses, %llu state values)\n", static_cast<unsigned long long>(t.nan_frames),
                  static_cast<unsigned long long>(t.nan_pose), static_cast<unsigned long long>(t.nan_state_values));
      std::printf("heap after init: %llu allocations, %llu violations\n",
                  static_cast<unsigned long long>(t.allocs_after_init), static_cast<unsigned long long>(t.violations));
      std::printf("memory (%s): VmRSS %llu kB after %llu frames, %llu kB at the end; VmHWM %llu -> %llu kB\n",
                  t.segments_locked == t.segments ? "locked (mlockall)" : t.segments_locked == 0 ? "pageable" : "partly locked",
                  static_cast<unsigned long long>(t.rss_1000), static_cast<unsigned long long>(kRssSampleFrame),
                  static_cast<unsigned long long>(t.rss_end), static_cast<unsigned long long>(t.hwm_1000),
                  static_cast<unsigned long long>(t.hwm_end));
      std::printf("recovery: max %llu frames after a fault (bound %u), %llu over the bound, %llu losses still open at a "
                  "segment end; scene losses %llu (longest %llu frames)\n",
                  static_cast<unsigned long long>(t.max_recovery), bound,
                  static_cast<unsigned long long>(t.recovery_violations), static_cast<unsigned long long>(t.open_at_end),
                  static_cast<unsigned long long>(t.scene_losses), static_cast<unsigned long long>(t.max_scene_loss));
      std::printf("deadlines: virtual time: %llu frames dropped late (%llu with no fault before); wall clock of this "
                  "host: %llu over budget (%llu within %u frames of a fault, %llu not)\n",
                  static_cast<unsigned long long>(t.dropped_late), static_cast<unsigned long long>(t.late_unattributed),
                  static_cast<unsigned long long>(t.deadline_misses), static_cast<unsigned long long>(t.misses_near_fault),
                  kFaultWindowFrames, static_cast<unsigned long long>(t.misses_clean));
      for (const std::string& f : failures) std::printf("FAIL: %s\n", f.c_str());
      if (failures.empty()) std::printf("PASS: every criterion\n");
    }
    std::string cls_json;
    for (int c = 0; c < kClassCount; ++c) {
      char b[320];
      std::snprintf(b, sizeof(b),
                    "%s\"%s\": {\"injected\": %llu, \"expected\": %llu, \"seen\": %llu, \"recoveries\": %llu, "
                    "\"max_recovery_frames\": %llu}",
                    c == 0 ? "" : ", ", kClassNames[c], static_cast<unsigned long long>(t.cls[c].injected),
                    static_cast<unsigned long long>(t.cls[c].expected), static_cast<unsigned long long>(t.cls[c].seen),
                    static_cast<unsigned long long>(t.cls[c].recoveries),
                    static_cast<unsigned long long>(t.cls[c].max_recovery_frames));
      cls_json += b;
    }
    std::string fail_json;
    for (const std::string& f : failures) fail_json += (fail_json.empty() ? "\"" : ", \"") + f + "\"";
    char head[2048];
    std::snprintf(
        head, sizeof(head),
        "{\"frames\": %llu, \"faults_injected\": %llu, \"crashes\": 0, \"nan_count\": %llu, \"allocs_after_init\": %llu, "
        "\"rss_kb_after_1000\": %llu, \"rss_kb_end\": %llu, \"max_recovery_frames\": %llu, \"deadline_misses\": %llu, "
        "\"legs\": %llu, \"legs_planned\": %zu, \"segments\": %llu, \"hwm_kb_after_1000\": %llu, \"hwm_kb_end\": %llu, "
        "\"recovery_bound_frames\": %u, \"recovery_violations\": %llu, \"open_at_segment_end\": %llu, "
        "\"dropped_late\": %llu, \"late_unattributed\": %llu, \"deadline_misses_near_fault\": %llu, "
        "\"deadline_misses_clean\": %llu, \"scene_losses\": %llu, \"max_scene_loss_frames\": %llu, "
        "\"segments_memory_locked\": %llu, \"max_fault_loss_frames\": %llu, \"kidnaps_flagged\": %llu, "
        "\"kidnaps_followed\": %llu, \"pass\": %s, ",
        static_cast<unsigned long long>(t.frames), static_cast<unsigned long long>(faults_injected),
        static_cast<unsigned long long>(t.nan_frames), static_cast<unsigned long long>(t.allocs_after_init),
        static_cast<unsigned long long>(t.rss_1000), static_cast<unsigned long long>(t.rss_end),
        static_cast<unsigned long long>(t.max_recovery), static_cast<unsigned long long>(t.deadline_misses),
        static_cast<unsigned long long>(legs_done), legs.size(), static_cast<unsigned long long>(t.segments),
        static_cast<unsigned long long>(t.hwm_1000), static_cast<unsigned long long>(t.hwm_end), bound,
        static_cast<unsigned long long>(t.recovery_violations), static_cast<unsigned long long>(t.open_at_end),
        static_cast<unsigned long long>(t.dropped_late), static_cast<unsigned long long>(t.late_unattributed),
        static_cast<unsigned long long>(t.misses_near_fault), static_cast<unsigned long long>(t.misses_clean),
        static_cast<unsigned long long>(t.scene_losses), static_cast<unsigned long long>(t.max_scene_loss),
        static_cast<unsigned long long>(t.segments_locked), static_cast<unsigned long long>(t.max_fault_loss),
        static_cast<unsigned long long>(t.kidnaps_flagged), static_cast<unsigned long long>(t.kidnaps_followed),
        failures.empty() ? "true" : "false");
    return {std::string(head) + "\"failures\": [" + fail_json + "], \"classes\": {" + cls_json + "}}", failures};
  };

  for (const Item& item : order) {
    const Leg& leg = legs[item.leg];
    const std::size_t li = item.leg;
    const std::uint64_t si = item.seg;
    LegFigures& lf = t.legs[li];
    const std::uint64_t seg_frames = leg.frames / leg.segments + (si < leg.frames % leg.segments ? 1 : 0);
    if (seg_frames == 0) continue;
    Rng rng{Mix(seed * 1000003u + leg.table_index * 7919u + si)};
    const Profile& p = *leg.profile;
    AppConfig c = base;
    c.loop.max_frames = seg_frames;
    c.sim.scenario = static_cast<int>(leg.scenario->scenario);
    c.sim.world_seed = 1 + rng.Below(1000);
    c.sim.fault_seed = rng.Next() & 0xffffffffu;
    c.sim.drop_left = c.sim.drop_right = p.drop_side;
    c.sim.drop_both = p.drop_both;
    c.sim.missed_pulse = p.missed_pulse;
    c.sim.duplicate_buffer = p.duplicate_buffer;
    c.sim.black_frame = p.black_frame;
    c.sim.saturated_frame = p.saturated_frame;
    c.sim.timestamp_jump = p.timestamp_jump;
    c.sim.timestamp_jitter_ns = p.jitter_ns;
    // One device loss in the first half (0.25 .. 5 s) and one kidnapping (up to 40 s of the
    // scenario ahead, less where the world ends) in the second half, at random pulses.
    const std::uint64_t half = std::max<std::uint64_t>(seg_frames / 2, 4);
    c.sim.vanish_at_pulse = static_cast<std::int64_t>(half / 4 + rng.Below(half / 2));
    c.sim.vanish_pulses = static_cast<std::int64_t>(5 + rng.Below(96));
    c.sim.kidnap_at_frame = static_cast<std::int64_t>(half + half / 4 + rng.Below(half / 2));
    double max_jump = 40.0;
    if (leg.scenario->duration_s > 0.0) {
      max_jump = std::max(1.0, std::min(max_jump, leg.scenario->duration_s - static_cast<double>(seg_frames) / fps - 5.0));
    }
    c.sim.kidnap_jump_s = 1.0 + (max_jump - 1.0) * rng.Uniform();
    if (!leg.scenario->kidnap) c.sim.kidnap_at_frame = -1;
    const bool starved = si % 2 == 1;
    if (starved) {
      // Pool exhaustion: a small landmark pool and dense features (one per 16 px cell).
      c.window.max_landmarks = p.starved_landmarks;
      c.frontend.grid_cell_px = 16;
    }
    Segment s;
    s.scenario = leg.scenario;
    s.profile = &p;
    s.totals = &t;
    s.leg = &lf;
    s.rng = Rng{rng.Next()};
    std::snprintf(t.progress, sizeof(t.progress), "%s segment %llu/%llu", lf.name.c_str(),
                  static_cast<unsigned long long>(si + 1), static_cast<unsigned long long>(leg.segments));
    std::snprintf(g_crash_line, sizeof(g_crash_line), "{\"frames\": %llu, \"crashes\": 1, \"crashed_in\": \"%s\"}\n",
                  static_cast<unsigned long long>(t.frames), t.progress);

    if (t.trace_kidnap) {
      char line[200];
      std::snprintf(line, sizeof(line), "trace %s: world_seed %llu fault_seed %llu kidnap_at_frame %lld kidnap_jump_s %.3f max_landmarks %u\n",
                    t.progress, static_cast<unsigned long long>(c.sim.world_seed), static_cast<unsigned long long>(c.sim.fault_seed),
                    static_cast<long long>(c.sim.kidnap_at_frame), c.sim.kidnap_jump_s, c.window.max_landmarks);
      WriteOut(line);
    }
    auto app = std::make_unique<App>();
    app->SetFrameHook(FrameHook, &s);
    app->SetObservationHook(TamperHook, &s);
    ConfigError err;
    if (!app->Init(c, &err).ok() || !app->Arm().ok()) {
      std::printf("swba_soak: %s: init failed: %s\n", t.progress, err.text);
      return 1;
    }
    const std::uint64_t frames_before = t.frames;
    (void)app->Run();
    (void)ReadRss(&t.rss_end, &t.hwm_end);  // the end of this segment's run
    (void)app->Shutdown();
    const bool open_fault_loss = s.ep.open && s.ep.fault_related;
    s.ep.open = false;  // censored at the segment's end: counted, not measured
    if (open_fault_loss) {
      ++t.open_at_end;
      // Not recovered by the end: over the bound already is a failure too.
      const std::int64_t since = static_cast<std::int64_t>(s.frame) - 1 - s.last_fault_frame;
      if (since > static_cast<std::int64_t>(leg.scenario->recovery_bound_frames)) ++t.recovery_violations;
    }

    // Per-segment accounting (the heap is allowed again).
    const LoopHealth& h = app->health();
    const WindowHealth& w = app->estimator_health();
    const drivers::SimFaultCounters inj = SimCamera(*app).InjectedFaults();
    const hal::CameraStats cs = app->board().camera().Stats();
    const hal::SyncCounters& sy = cs.sync;
    ClassFigures* k = t.cls;
    k[kDropLeft].injected += inj.dropped_left;
    k[kDropLeft].expected += inj.dropped_left + inj.dropped_both;
    k[kDropLeft].seen += sy.left.sequence_gaps;
    k[kDropRight].injected += inj.dropped_right;
    k[kDropRight].expected += inj.dropped_right + inj.dropped_both;
    k[kDropRight].seen += sy.right.sequence_gaps;
    for (int cl : {kDropBoth, kMissedTrigger}) {
      k[cl].expected += inj.dropped_both + inj.missed_pulses;
      k[cl].seen += sy.dropped_both;
    }
    k[kDropBoth].injected += inj.dropped_both;
    k[kMissedTrigger].injected += inj.missed_pulses;
    k[kDuplicate].injected += inj.duplicated;
    k[kDuplicate].expected += inj.duplicated;
    k[kDuplicate].seen += sy.left.duplicated + sy.right.duplicated;
    k[kBlack].injected += inj.black;
    k[kBlack].expected += inj.black;
    k[kBlack].seen += cs.black_frames;
    k[kSaturated].injected += inj.saturated;
    k[kSaturated].expected += inj.saturated;
    k[kSaturated].seen += cs.saturated_frames;
    k[kTimestampJump].injected += inj.timestamp_jumps;
    k[kTimestampJump].expected += inj.timestamp_jumps;
    k[kTimestampJump].seen += sy.left.unmatched + sy.right.unmatched;
    k[kJitter].injected += p.jitter_ns > 0 ? sy.left.frames + sy.right.frames : 0;
    k[kJitter].seen += sy.left.unmatched + sy.right.unmatched -
                       std::min(sy.left.unmatched + sy.right.unmatched, inj.timestamp_jumps);
    k[kVanish].injected += inj.vanished;
    k[kVanish].expected += inj.vanished;
    k[kVanish].seen += (cs.device_lost == inj.vanished && h.device_lost == inj.vanished &&
                        cs.device_recovered == inj.vanished) ? inj.vanished : 0;
    k[kKidnap].injected += inj.kidnapped;
    k[kKidnap].expected += inj.kidnapped;
    k[kKidnap].seen += s.kidnaps_flagged + s.kidnaps_followed;
    k[kNonFinite].injected += s.tampered;
    k[kNonFinite].expected += s.tampered;
    k[kNonFinite].seen += w.rejected_nonfinite;
    const bool must_evict = starved && leg.scenario->can_starve;
    k[kPoolStarved].injected += must_evict ? 1 : 0;
    k[kPoolStarved].expected += must_evict ? 1 : 0;
    k[kPoolStarved].seen += must_evict && w.landmarks_evicted > 0 ? 1 : 0;
    (starved ? t.evicted_starved : t.evicted_normal) += w.landmarks_evicted;
    (starved ? t.keyframes_starved : t.keyframes_normal) += w.keyframes;

    if (app->memory_locked()) ++t.segments_locked;
    const std::uint64_t allocs = app->allocations_after_init();
    t.allocs_after_init += allocs;
    t.violations += app->violations_after_init();
    t.deadline_misses += h.deadline_misses;
    t.dropped_late += h.dropped_late;
    ++t.segments;
    lf.frames += t.frames - frames_before;
    ++lf.segments;
    lf.keyframes += w.keyframes;
    lf.degraded += h.degraded;
    lf.reinit += h.reinitialisations;
    lf.dropped_late += h.dropped_late;
    lf.deadline_misses += h.deadline_misses;
    lf.fe_errors += h.frontend_errors;
    lf.timeouts += h.timeouts;
    lf.evicted += w.landmarks_evicted;
    lf.ms_max = std::max(lf.ms_max, h.total_ms_max);
    lf.rss_end_kb = t.rss_end;
    if (!quiet) {
      std::printf("  %-32s seg %2llu: %5llu frames kf %4llu degraded %4llu reinit %2llu fe_err %3llu timeouts %3llu "
                  "late %llu misses %llu nonfinite %llu/%llu evicted %llu gate %llu kidnap %llu/%llu heap %llu rss %llu kB%s\n",
                  lf.name.c_str(), static_cast<unsigned long long>(si), static_cast<unsigned long long>(h.frames),
                  static_cast<unsigned long long>(w.keyframes), static_cast<unsigned long long>(h.degraded),
                  static_cast<unsigned long long>(h.reinitialisations), static_cast<unsigned long long>(h.frontend_errors),
                  static_cast<unsigned long long>(h.timeouts), static_cast<unsigned long long>(h.dropped_late),
                  static_cast<unsigned long long>(h.deadline_misses), static_cast<unsigned long long>(w.rejected_nonfinite),
                  static_cast<unsigned long long>(s.tampered), static_cast<unsigned long long>(w.landmarks_evicted),
                  static_cast<unsigned long long>(w.motion_gate_frames), static_cast<unsigned long long>(s.kidnaps_flagged + s.kidnaps_followed), static_cast<unsigned long long>(inj.kidnapped),
                  static_cast<unsigned long long>(allocs), static_cast<unsigned long long>(t.rss_end),
                  starved ? " (pool-starved)" : "");
      // The figures so far, in case the run is stopped before its end.
      std::printf("soak-interim %s\n", summarize(false).first.c_str());
      std::fflush(stdout);
    }
  }
  const auto result = summarize(true);
  std::printf("%s\n", result.first.c_str());
  return result.second.empty() ? 0 : 1;
}
