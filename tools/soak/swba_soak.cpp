// swba_soak: the soak test. The whole application loop (App with board `sim`, the code
// swba_fw runs) in deterministic virtual-time mode for --frames frames, split into legs over
// every scenario of kScenarios x every fault profile of kProfiles, with seeded, randomized
// faults. Every leg is a series of segments; a segment is one Init -> Arm -> Run -> Shutdown
// of a fresh App (the one-shot faults, device loss and kidnapping, happen once per segment;
// every other segment runs with a starved landmark pool).
//
//   swba_soak [--frames N] [--seed S] [--config FILE] [--scenarios a,b] [--profiles a,b]
//             [--out DIR] [--segment-frames N] [--loops] [--quiet]
//
// All legs run in this one process, one after the other: memory is measured over the whole
// run, and a crash ends it (a fatal-signal handler prints a JSON line with "crashes": 1 and
// the leg, then the signal kills the process as usual). Checks, all printed, each a reason
// for a non-zero exit when it fails: no NaN/inf in any published pose or in the estimator's
// state after any frame; 0 heap allocations after init in every segment; VmRSS and VmHWM at
// the end within 1% of their values after the first 1000 frames; every injected fault seen by
// its counter; recovery to good tracking within the scenario's bound after each fault;
// frames late in virtual time only right after a fault. Wall-clock deadline misses are
// reported, not judged (see docs/soak.md). --loops also runs every keyframe through the
// loop detector (estimator/loop, a fresh database per segment) and counts the accepted
// loops true or false against ground truth (tools/loop_eval/loop_truth.hpp): reported, and
// a false loop fails the run. Last stdout line: one JSON object.
//
// This file: the scenario and profile tables, the plan (legs, segments, the interleaved run
// order) and the segments themselves (config, run, per-segment accounting). The per-frame
// hooks are in soak_hooks.cpp, the criteria and the report in soak_summary.cpp.
#include <malloc.h>
#include <signal.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/app/config.hpp"
#include "soak_internal.hpp"

using namespace swba;
using namespace swba::app;
using namespace swba::soak;

namespace {

// ---- The tables (data: add a row for a new scenario or profile) -----------------------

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

const Profile kProfiles[] = {
    {"realistic", 0.01, 0.002, 0.002, 0.002, 0.002, 0.002, 0.001, 20000, 0.005, 2, 2500, 128},
    {"brutal", 0.20, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05, 90000, 0.10, 20, 1000, 32},
};

// ---- Crash reporting -------------------------------------------------------------------

char g_crash_line[512] = "{\"crashes\": 1}\n";
void OnFatal(int sig) {
  WriteOut("swba_soak: FATAL SIGNAL during the run\n");
  WriteOut(g_crash_line);
  signal(sig, SIG_DFL);
  raise(sig);
}

void InstallCrashHandler() {
  struct sigaction sa {};
  sa.sa_handler = OnFatal;
  sigemptyset(&sa.sa_mask);
  for (int sig : {SIGSEGV, SIGABRT, SIGFPE, SIGBUS, SIGILL}) sigaction(sig, &sa, nullptr);
}

// ---- The command line ------------------------------------------------------------------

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
               "  --loops             every keyframe through the loop detector; accepted loops judged true/false\n"
               "  --dynamic-mmap-threshold  leave glibc's mmap threshold dynamic\n");
  return 2;
}

struct Options {
  std::uint64_t frames = 100000, seed = 1;
  std::uint32_t segment_override = 0;
  std::string config_path = std::string(SWBA_SOURCE_DIR) + "/config/sim.yaml";
  std::string out_dir = "build/soak_out";
  std::vector<std::string> scen_sel, prof_sel;
  bool quiet = false, mlock = true, fixed_mmap_threshold = true, loops = false;
};

// False on an unknown or incomplete option.
bool ParseOptions(int argc, char** argv, Options* o) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has = i + 1 < argc;
    if (a == "--frames" && has) o->frames = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--seed" && has) o->seed = std::strtoull(argv[++i], nullptr, 10);
    else if (a == "--config" && has) o->config_path = argv[++i];
    else if (a == "--scenarios" && has) o->scen_sel = Split(argv[++i]);
    else if (a == "--profiles" && has) o->prof_sel = Split(argv[++i]);
    else if (a == "--out" && has) o->out_dir = argv[++i];
    else if (a == "--segment-frames" && has) o->segment_override = static_cast<std::uint32_t>(std::strtoul(argv[++i], nullptr, 10));
    else if (a == "--quiet") o->quiet = true;
    else if (a == "--loops") o->loops = true;
    else if (a == "--no-mlock") o->mlock = false;
    else if (a == "--dynamic-mmap-threshold") o->fixed_mmap_threshold = false;
    else return false;
  }
  return true;
}

ConfigTree g_tree;  // large: static storage

// The config every segment starts from: the file's, on board `sim`, in deterministic
// virtual time, silent, with nothing recorded or written. False (after saying why) when
// the file does not load.
bool LoadBaseConfig(const Options& o, AppConfig* base) {
  ConfigError error;
  if (!LoadConfig(o.config_path.c_str(), &g_tree, base, &error).ok()) {
    std::fprintf(stderr, "swba_soak: %s\n", error.text);
    return false;
  }
  base->board = BoardKind::kSim;
  base->loop.deterministic = true;
  // With loop_closure on (config/sim.yaml), a correction is applied at its due frame only
  // if the thread is done in time; on a loaded host the thread (nice 10, one core) can take
  // seconds, and a wait that runs out would make the run depend on the host. A slow host
  // makes the soak slower instead, never different (a wait that still runs out fails it).
  base->loop_closure.wait_ms = 60000.0;
  base->loop.health_period_s = 0.0;
  base->loop.progress_period_s = 0.0;
  base->output.quiet = true;
  base->output.record_capacity = 0;  // the frame hook sees every frame; nothing to keep
  base->output.write_report = false;
  // As deployed (config/board.yaml): memory locked at Init, so resident memory is what was
  // mapped, not what happened to be touched yet. --no-mlock measures the pageable process.
  base->loop.mlockall = o.mlock;
  std::snprintf(base->output.directory, sizeof(base->output.directory), "%s", o.out_dir.c_str());
  return true;
}

// ---- The plan --------------------------------------------------------------------------

// The selected legs, their frames, then their segments: the profile's length, shorter
// where the world ends (duration_s minus a margin for the kidnapping jump). False when
// nothing is selected or there are fewer frames than legs.
bool PlanLegs(const Options& o, double fps, std::vector<Leg>* legs) {
  std::uint64_t table_index = 0;
  for (const ScenarioRow& sr : kScenarios) {
    for (const Profile& p : kProfiles) {
      if (Selected(o.scen_sel, sr.name) && Selected(o.prof_sel, p.name)) legs->push_back({&sr, &p, 0, 0, table_index});
      ++table_index;
    }
  }
  if (legs->empty() || o.frames < legs->size()) return false;
  for (std::size_t li = 0; li < legs->size(); ++li) {
    Leg& leg = (*legs)[li];
    leg.frames = o.frames / legs->size() + (li < o.frames % legs->size() ? 1 : 0);
    std::uint64_t seg_len = o.segment_override > 0 ? o.segment_override : leg.profile->segment_frames;
    if (leg.scenario->duration_s > 0.0) {
      seg_len = std::min<std::uint64_t>(seg_len, static_cast<std::uint64_t>((leg.scenario->duration_s - 10.0) * fps));
    }
    leg.segments = std::max<std::uint64_t>(1, (leg.frames + seg_len - 1) / seg_len);
  }
  return true;
}

struct Item {
  std::size_t leg;
  std::uint64_t seg;
  double key;
};

// The run order interleaves the legs segment by segment (each leg advances in proportion),
// so a run stopped early has still covered every scenario and profile.
std::vector<Item> RunOrder(const std::vector<Leg>& legs) {
  std::vector<Item> order;
  for (std::size_t li = 0; li < legs.size(); ++li) {
    for (std::uint64_t si = 0; si < legs[li].segments; ++si) {
      order.push_back({li, si, (static_cast<double>(si) + 0.5) / static_cast<double>(legs[li].segments)});
    }
  }
  std::stable_sort(order.begin(), order.end(), [](const Item& a, const Item& b) { return a.key < b.key; });
  return order;
}

// ---- One segment -----------------------------------------------------------------------

// The segment's config: the world and fault seeds, the profile's fault rates, one device
// loss in the first half (0.25 .. 5 s) and one kidnapping (up to 40 s of the scenario
// ahead, less where the world ends) in the second half, at random pulses; on pool-starved
// segments a small landmark pool and dense features (one per 16 px cell).
AppConfig SegmentConfig(const AppConfig& base, const Leg& leg, std::uint64_t seg_frames, bool starved, Rng& rng) {
  const Profile& p = *leg.profile;
  const double fps = base.fps;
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
  if (starved) {
    c.window.max_landmarks = p.starved_landmarks;
    c.frontend.grid_cell_px = 16;
  }
  return c;
}

// What the segment injected against what its counters saw, per fault class.
void AccountFaults(App& app, const Segment& s, const Leg& leg, bool starved, Totals* t) {
  const WindowHealth& w = app.estimator_health();
  const LoopHealth& h = app.health();
  const drivers::SimFaultCounters inj = SimCamera(app).InjectedFaults();
  const hal::CameraStats cs = app.board().camera().Stats();
  const hal::SyncCounters& sy = cs.sync;
  ClassFigures* k = t->cls;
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
  k[kJitter].injected += leg.profile->jitter_ns > 0 ? sy.left.frames + sy.right.frames : 0;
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
  (starved ? t->evicted_starved : t->evicted_normal) += w.landmarks_evicted;
  (starved ? t->keyframes_starved : t->keyframes_normal) += w.keyframes;
}

// The segment's loop, memory and pool figures into the totals and its leg's figures.
void AccountSegment(App& app, std::uint64_t frames_before, Totals* t, LegFigures* lf) {
  const LoopHealth& h = app.health();
  const WindowHealth& w = app.estimator_health();
  if (app.memory_locked()) ++t->segments_locked;
  t->allocs_after_init += app.allocations_after_init();
  t->violations += app.violations_after_init();
  t->deadline_misses += h.deadline_misses;
  t->dropped_late += h.dropped_late;
  const CorrectionHealth& ch = app.correction_health();
  t->corrections += ch.corrections;
  t->correction_waits_late += ch.late_waits;
  t->correction_late += ch.late;
  ++t->segments;
  lf->frames += t->frames - frames_before;
  ++lf->segments;
  lf->keyframes += w.keyframes;
  lf->degraded += h.degraded;
  lf->reinit += h.reinitialisations;
  lf->dropped_late += h.dropped_late;
  lf->deadline_misses += h.deadline_misses;
  lf->fe_errors += h.frontend_errors;
  lf->timeouts += h.timeouts;
  lf->evicted += w.landmarks_evicted;
  lf->ms_max = std::max(lf->ms_max, h.total_ms_max);
  lf->rss_end_kb = t->rss_end;
}

// The segment's line, then the figures so far (in case the run is stopped before its end).
void PrintSegment(App& app, const Segment& s, const LegFigures& lf, std::uint64_t si, bool starved, const Totals& t,
                  const std::vector<Leg>& legs) {
  using U = unsigned long long;
  const LoopHealth& h = app.health();
  const WindowHealth& w = app.estimator_health();
  const drivers::SimFaultCounters inj = SimCamera(app).InjectedFaults();
  std::printf("  %-32s seg %2llu: %5llu frames kf %4llu degraded %4llu reinit %2llu fe_err %3llu timeouts %3llu "
              "late %llu misses %llu nonfinite %llu/%llu evicted %llu gate %llu kidnap %llu/%llu corr %llu waits_late %llu "
              "heap %llu rss %llu kB%s\n",
              lf.name.c_str(), static_cast<U>(si), static_cast<U>(h.frames), static_cast<U>(w.keyframes),
              static_cast<U>(h.degraded), static_cast<U>(h.reinitialisations), static_cast<U>(h.frontend_errors),
              static_cast<U>(h.timeouts), static_cast<U>(h.dropped_late), static_cast<U>(h.deadline_misses),
              static_cast<U>(w.rejected_nonfinite), static_cast<U>(s.tampered), static_cast<U>(w.landmarks_evicted),
              static_cast<U>(w.motion_gate_frames), static_cast<U>(s.kidnaps_flagged + s.kidnaps_followed),
              static_cast<U>(inj.kidnapped), static_cast<U>(app.correction_health().corrections),
              static_cast<U>(app.correction_health().late_waits), static_cast<U>(app.allocations_after_init()),
              static_cast<U>(t.rss_end),
              starved ? " (pool-starved)" : "");
  std::printf("soak-interim %s\n", Summarize(t, legs, false).first.c_str());
  std::fflush(stdout);
}

// A loss a fault started and that is still open at the segment's end is censored: counted,
// not measured; over the bound already, it is a failure too.
void CloseSegment(Segment& s, const Leg& leg, Totals* t) {
  const bool open_fault_loss = s.ep.open && s.ep.fault_related;
  s.ep.open = false;
  if (!open_fault_loss) return;
  ++t->open_at_end;
  const std::int64_t since = static_cast<std::int64_t>(s.frame) - 1 - s.last_fault_frame;
  if (since > static_cast<std::int64_t>(leg.scenario->recovery_bound_frames)) ++t->recovery_violations;
}

// --loops: an empty database for the segment (Init reuses the slots of the last one), with
// the App's camera model. Between App::Init and Arm: the heap is still allowed.
bool StartLoopCheck(App& app, Totals* t) {
  if (t->loop_check == nullptr) return true;
  LoopCheck& L = *t->loop_check;
  const Status st = L.detector.Init(loop::LoopConfig{}, app.frontend().model());
  if (!st.ok()) {
    std::printf("swba_soak: loop detector: %s\n", st.ToText().c_str);
    return false;
  }
  L.truth.clear();
  L.next_id = 0;
  L.false_logged = 0;
  return true;
}

void PrintFalseLoops(const LoopCheck& L, const LegFigures& lf) {
  for (int k = 0; k < L.false_logged; ++k) {
    const FalseLoopRecord& f = L.false_log[k];
    std::printf("  %s: FALSE loop kf %llu -> %llu: %d inliers, %d cells, error %.3f m %.2f deg, overlap %.2f\n",
                lf.name.c_str(), static_cast<unsigned long long>(f.query_id),
                static_cast<unsigned long long>(f.match_id), f.inliers, f.cells, f.err_m, f.err_deg, f.overlap);
  }
}

// One Init -> Arm -> Run -> Shutdown of a fresh App, and its accounting. False when the
// App cannot start.
bool RunSegment(const AppConfig& base, const Options& o, const std::vector<Leg>& legs, const Item& item, Totals* t) {
  const Leg& leg = legs[item.leg];
  const std::uint64_t si = item.seg;
  LegFigures& lf = t->legs[item.leg];
  const std::uint64_t seg_frames = leg.frames / leg.segments + (si < leg.frames % leg.segments ? 1 : 0);
  if (seg_frames == 0) return true;
  Rng rng{Mix(o.seed * 1000003u + leg.table_index * 7919u + si)};
  const bool starved = si % 2 == 1;
  const AppConfig c = SegmentConfig(base, leg, seg_frames, starved, rng);
  Segment s;
  s.scenario = leg.scenario;
  s.profile = leg.profile;
  s.totals = t;
  s.leg = &lf;
  s.rng = Rng{rng.Next()};
  std::snprintf(t->progress, sizeof(t->progress), "%s segment %llu/%llu", lf.name.c_str(),
                static_cast<unsigned long long>(si + 1), static_cast<unsigned long long>(leg.segments));
  std::snprintf(g_crash_line, sizeof(g_crash_line), "{\"frames\": %llu, \"crashes\": 1, \"crashed_in\": \"%s\"}\n",
                static_cast<unsigned long long>(t->frames), t->progress);
  if (t->trace_kidnap) {
    char line[200];
    std::snprintf(line, sizeof(line), "trace %s: world_seed %llu fault_seed %llu kidnap_at_frame %lld kidnap_jump_s %.3f max_landmarks %u\n",
                  t->progress, static_cast<unsigned long long>(c.sim.world_seed), static_cast<unsigned long long>(c.sim.fault_seed),
                  static_cast<long long>(c.sim.kidnap_at_frame), c.sim.kidnap_jump_s, c.window.max_landmarks);
    WriteOut(line);
  }
  auto app = std::make_unique<App>();
  app->SetFrameHook(FrameHook, &s);
  app->SetObservationHook(TamperHook, &s);
  ConfigError err;
  if (!app->Init(c, &err).ok() || !StartLoopCheck(*app, t) || !app->Arm().ok()) {
    std::printf("swba_soak: %s: init failed: %s\n", t->progress, err.text);
    return false;
  }
  const std::uint64_t frames_before = t->frames;
  (void)app->Run();
  (void)ReadRss(&t->rss_end, &t->hwm_end);  // the end of this segment's run
  (void)app->Shutdown();
  CloseSegment(s, leg, t);
  // Per-segment accounting (the heap is allowed again).
  AccountFaults(*app, s, leg, starved, t);
  AccountSegment(*app, frames_before, t, &lf);
  if (t->loop_check != nullptr) PrintFalseLoops(*t->loop_check, lf);
  if (!o.quiet) PrintSegment(*app, s, lf, si, starved, *t, legs);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!ParseOptions(argc, argv, &o)) return Usage();
  // The soak initialises a fresh App per segment, dozens of times in one process (swba_fw
  // does it once). glibc raises its mmap threshold to the size of the first large block
  // freed (the 2.9 MB arena of the first App), so later Inits take their buffers from the
  // brk heap instead of fresh mappings, and the heap's layout and size differ from the first
  // segment's. A fixed threshold (128 KiB, glibc's default) makes every Init map the same.
  if (o.fixed_mmap_threshold) (void)mallopt(M_MMAP_THRESHOLD, 128 * 1024);
  AppConfig base;
  if (!LoadBaseConfig(o, &base)) return 2;
  std::vector<Leg> legs;
  if (!PlanLegs(o, base.fps, &legs)) {
    std::fprintf(stderr, "swba_soak: no legs selected (or fewer frames than legs)\n");
    return 2;
  }
  const std::vector<Item> order = RunOrder(legs);
  InstallCrashHandler();

  Totals t;
  t.quiet = o.quiet;
  t.trace_kidnap = std::getenv("SWBA_SOAK_TRACE_KIDNAP") != nullptr;
  t.trace_all = t.trace_kidnap && std::getenv("SWBA_SOAK_TRACE_ALL") != nullptr;
  t.planned_frames = o.frames;
  t.legs.resize(legs.size());
  std::unique_ptr<LoopCheck> loop_check;
  if (o.loops) {
    // Before the first segment, so that every segment's memory is the same.
    loop_check = std::make_unique<LoopCheck>();
    std::uint64_t max_segment = 0;
    for (const Leg& l : legs) max_segment = std::max(max_segment, (l.frames + l.segments - 1) / l.segments);
    loop_check->truth.reserve(max_segment);  // at most one keyframe per frame
    t.loop_check = loop_check.get();
  }
  for (std::size_t li = 0; li < legs.size(); ++li) {
    t.legs[li].name = std::string(legs[li].scenario->name) + "/" + legs[li].profile->name;
  }
  std::printf("swba_soak: %llu frames over %zu legs, %zu segments (%s, seed %llu), deterministic virtual time\n",
              static_cast<unsigned long long>(o.frames), legs.size(), order.size(), o.config_path.c_str(),
              static_cast<unsigned long long>(o.seed));
  std::fflush(stdout);
  for (const Item& item : order) {
    if (!RunSegment(base, o, legs, item, &t)) return 1;
  }
  const auto result = Summarize(t, legs, true);
  std::printf("%s\n", result.first.c_str());
  return result.second.empty() ? 0 : 1;
}
