// The soak's verdict: Summarize turns the totals of the segments run so far into the list
// of failed criteria (Failures: every criterion of docs/soak.md, each with its reason), the
// printed tables (per leg, per fault class, then the totals: only for the final summary)
// and one JSON object (the last stdout line of the run, and of each soak-interim line).
// After the segments: std::string and std::vector are fine here.
#include <algorithm>
#include <cstdio>

#include "soak_internal.hpp"

namespace swba::soak {
namespace {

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

using U = unsigned long long;

// Injected faults of every class but the jitter (which is on every stamp).
std::uint64_t FaultsInjected(const Totals& t) {
  std::uint64_t faults_injected = 0;
  for (int c = 0; c < kClassCount; ++c) {
    if (c != kJitter) faults_injected += t.cls[c].injected;
  }
  return faults_injected;
}

// The criteria that failed, each as its reason.
std::vector<std::string> Failures(const Totals& t) {
  std::vector<std::string> failures;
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
  if (t.correction_waits_late != 0 || t.correction_late != 0) {
    failures.push_back("a correction came late: the output depended on the host's speed");
  }
  if (t.loop_check != nullptr && t.loops.false_loops != 0) failures.push_back("a false loop was accepted");
  return failures;
}

void PrintLegTable(const Totals& t) {
  std::printf("\nlegs:\n  %-32s %7s %4s %6s %8s %6s %6s %6s %7s %8s %6s %9s %9s\n", "leg", "frames", "segs", "kf",
              "degraded", "reinit", "fe_err", "late", "misses", "max_rec", "scene", "max_scene", "rss_kB");
  for (const LegFigures& l : t.legs) {
    std::printf("  %-32s %7llu %4llu %6llu %8llu %6llu %6llu %6llu %7llu %8llu %6llu %9llu %9llu\n", l.name.c_str(),
                static_cast<U>(l.frames), static_cast<U>(l.segments), static_cast<U>(l.keyframes),
                static_cast<U>(l.degraded), static_cast<U>(l.reinit), static_cast<U>(l.fe_errors),
                static_cast<U>(l.dropped_late), static_cast<U>(l.deadline_misses), static_cast<U>(l.max_recovery),
                static_cast<U>(l.scene_losses), static_cast<U>(l.max_scene_loss), static_cast<U>(l.rss_end_kb));
  }
}

void PrintLoopTable(const Totals& t) {
  std::printf("\nloops (every keyframe through the loop detector, a fresh database per segment):\n  %-32s %8s %7s %8s "
              "%6s %6s %10s %10s\n", "leg", "queried", "refused", "accepted", "true", "false", "max_err_m", "max_err_deg");
  for (const LegFigures& l : t.legs) {
    const LoopFigures& f = l.loops;
    std::printf("  %-32s %8llu %7llu %8llu %6llu %6llu %10.3f %10.2f\n", l.name.c_str(), static_cast<U>(f.keyframes),
                static_cast<U>(f.refused), static_cast<U>(f.accepted), static_cast<U>(f.true_loops),
                static_cast<U>(f.false_loops), f.max_true_err_m, f.max_true_err_deg);
  }
}

// "loops": {...} when --loops ran, else nothing.
std::string LoopsJson(const Totals& t) {
  if (t.loop_check == nullptr) return "";
  const LoopFigures& f = t.loops;
  char b[400];
  std::snprintf(b, sizeof(b),
                "\"loops\": {\"keyframes\": %llu, \"refused\": %llu, \"accepted\": %llu, \"true\": %llu, "
                "\"false\": %llu, \"truth_full\": %llu, \"max_true_err_m\": %.4f, \"max_true_err_deg\": %.3f}, ",
                static_cast<U>(f.keyframes), static_cast<U>(f.refused), static_cast<U>(f.accepted),
                static_cast<U>(f.true_loops), static_cast<U>(f.false_loops), static_cast<U>(f.truth_full),
                f.max_true_err_m, f.max_true_err_deg);
  return b;
}

void PrintClassTable(const Totals& t) {
  std::printf("\nfault classes:\n  %-20s %10s %10s %10s %10s %8s  %s\n", "class", "injected", "expected", "seen",
              "recoveries", "max_rec", "counter");
  for (int c = 0; c < kClassCount; ++c) {
    const ClassFigures& f = t.cls[c];
    std::printf("  %-20s %10llu %10llu %10llu %10llu %8llu  %s\n", kClassNames[c], static_cast<U>(f.injected),
                static_cast<U>(f.expected), static_cast<U>(f.seen), static_cast<U>(f.recoveries),
                static_cast<U>(f.max_recovery_frames), kCounterNames[c]);
  }
}

// What the final summary prints beside the JSON object: the two tables, the totals and
// the verdict.
void PrintTables(const Totals& t, std::size_t legs_planned, std::uint64_t legs_done, std::uint64_t faults_injected,
                 std::uint32_t bound, const std::vector<std::string>& failures) {
  PrintLegTable(t);
  PrintClassTable(t);
  if (t.loop_check != nullptr) {
    PrintLoopTable(t);
    std::printf("loops: %llu keyframes queried, %llu accepted: %llu true, %llu false\n",
                static_cast<U>(t.loops.keyframes), static_cast<U>(t.loops.accepted), static_cast<U>(t.loops.true_loops),
                static_cast<U>(t.loops.false_loops));
  }
  std::printf("pool: %llu landmarks evicted over %llu keyframes in pool-starved segments, %llu over %llu in the others\n",
              static_cast<U>(t.evicted_starved), static_cast<U>(t.keyframes_starved), static_cast<U>(t.evicted_normal),
              static_cast<U>(t.keyframes_normal));
  std::printf("kidnappings: %llu injected, %llu flagged degraded within %u frames, %llu followed by the estimate\n",
              static_cast<U>(t.cls[kKidnap].injected), static_cast<U>(t.kidnaps_flagged), kKidnapFlagFrames,
              static_cast<U>(t.kidnaps_followed));
  std::printf("corrections (loop_closure): %llu applied, %llu waits for the thread ran out, %llu applied late\n",
              static_cast<U>(t.corrections), static_cast<U>(t.correction_waits_late), static_cast<U>(t.correction_late));
  std::printf("\nframes %llu (planned %llu), legs %llu/%zu, segments %llu, faults injected %llu (+ jitter on every stamp)\n",
              static_cast<U>(t.frames), static_cast<U>(t.planned_frames), static_cast<U>(legs_done), legs_planned,
              static_cast<U>(t.segments), static_cast<U>(faults_injected));
  std::printf("non-finite: %llu frames (%llu poses, %llu state values)\n", static_cast<U>(t.nan_frames),
              static_cast<U>(t.nan_pose), static_cast<U>(t.nan_state_values));
  std::printf("heap after init: %llu allocations, %llu violations\n", static_cast<U>(t.allocs_after_init),
              static_cast<U>(t.violations));
  std::printf("memory (%s): VmRSS %llu kB after %llu frames, %llu kB at the end; VmHWM %llu -> %llu kB\n",
              t.segments_locked == t.segments ? "locked (mlockall)" : t.segments_locked == 0 ? "pageable" : "partly locked",
              static_cast<U>(t.rss_1000), static_cast<U>(kRssSampleFrame), static_cast<U>(t.rss_end),
              static_cast<U>(t.hwm_1000), static_cast<U>(t.hwm_end));
  std::printf("recovery: max %llu frames after a fault (bound %u), %llu over the bound, %llu losses still open at a "
              "segment end; scene losses %llu (longest %llu frames)\n",
              static_cast<U>(t.max_recovery), bound, static_cast<U>(t.recovery_violations),
              static_cast<U>(t.open_at_end), static_cast<U>(t.scene_losses), static_cast<U>(t.max_scene_loss));
  std::printf("deadlines: virtual time: %llu frames dropped late (%llu with no fault before); wall clock of this "
              "host: %llu over budget (%llu within %u frames of a fault, %llu not)\n",
              static_cast<U>(t.dropped_late), static_cast<U>(t.late_unattributed), static_cast<U>(t.deadline_misses),
              static_cast<U>(t.misses_near_fault), kFaultWindowFrames, static_cast<U>(t.misses_clean));
  for (const std::string& f : failures) std::printf("FAIL: %s\n", f.c_str());
  if (failures.empty()) std::printf("PASS: every criterion\n");
}

// "name": {"injected": .., "expected": .., "seen": .., ...} for every class.
std::string ClassesJson(const Totals& t) {
  std::string cls_json;
  for (int c = 0; c < kClassCount; ++c) {
    char b[320];
    std::snprintf(b, sizeof(b),
                  "%s\"%s\": {\"injected\": %llu, \"expected\": %llu, \"seen\": %llu, \"recoveries\": %llu, "
                  "\"max_recovery_frames\": %llu}",
                  c == 0 ? "" : ", ", kClassNames[c], static_cast<U>(t.cls[c].injected),
                  static_cast<U>(t.cls[c].expected), static_cast<U>(t.cls[c].seen),
                  static_cast<U>(t.cls[c].recoveries), static_cast<U>(t.cls[c].max_recovery_frames));
    cls_json += b;
  }
  return cls_json;
}

// The JSON object's leading figures, up to and including "pass".
std::string HeadJson(const Totals& t, std::size_t legs_planned, std::uint64_t legs_done,
                     std::uint64_t faults_injected, std::uint32_t bound, bool pass) {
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
      "\"kidnaps_followed\": %llu, \"corrections\": %llu, \"correction_waits_late\": %llu, "
      "\"correction_late\": %llu, \"pass\": %s, ",
      static_cast<U>(t.frames), static_cast<U>(faults_injected), static_cast<U>(t.nan_frames),
      static_cast<U>(t.allocs_after_init), static_cast<U>(t.rss_1000), static_cast<U>(t.rss_end),
      static_cast<U>(t.max_recovery), static_cast<U>(t.deadline_misses), static_cast<U>(legs_done), legs_planned,
      static_cast<U>(t.segments), static_cast<U>(t.hwm_1000), static_cast<U>(t.hwm_end), bound,
      static_cast<U>(t.recovery_violations), static_cast<U>(t.open_at_end), static_cast<U>(t.dropped_late),
      static_cast<U>(t.late_unattributed), static_cast<U>(t.misses_near_fault), static_cast<U>(t.misses_clean),
      static_cast<U>(t.scene_losses), static_cast<U>(t.max_scene_loss), static_cast<U>(t.segments_locked),
      static_cast<U>(t.max_fault_loss), static_cast<U>(t.kidnaps_flagged), static_cast<U>(t.kidnaps_followed),
      static_cast<U>(t.corrections), static_cast<U>(t.correction_waits_late), static_cast<U>(t.correction_late),
      pass ? "true" : "false");
  return head;
}

}  // namespace

std::pair<std::string, std::vector<std::string>> Summarize(const Totals& t, const std::vector<Leg>& legs, bool final) {
  const std::uint64_t faults_injected = FaultsInjected(t);
  const std::vector<std::string> failures = Failures(t);
  std::uint32_t bound = 0;
  for (const Leg& l : legs) bound = std::max(bound, l.scenario->recovery_bound_frames);
  std::uint64_t legs_done = 0;
  for (std::size_t li = 0; li < legs.size(); ++li) legs_done += t.legs[li].segments == legs[li].segments ? 1u : 0u;
  if (final) PrintTables(t, legs.size(), legs_done, faults_injected, bound, failures);
  std::string fail_json;
  for (const std::string& f : failures) fail_json += (fail_json.empty() ? "\"" : ", \"") + f + "\"";
  return {HeadJson(t, legs.size(), legs_done, faults_injected, bound, failures.empty()) + LoopsJson(t) + "\"failures\": [" + fail_json +
              "], \"classes\": {" + ClassesJson(t) + "}}",
          failures};
}

}  // namespace swba::soak
