// RunApplication: the program around App that swba_fw and swba_replay share.
//
// Overview
//   signals -> Init -> Arm -> Run -> Shutdown -> report. StartDevices installs the
//   SIGINT/SIGTERM stop flag, initialises the App (every allocation of the run happens
//   there), connects systemd notification when $NOTIFY_SOCKET asks for it and arms the
//   devices; App::Run then owns the loop until the flag, the end of the recording or
//   loop.max_frames. With record.directory, a Recorder (recorder.hpp) is started before
//   Arm and stopped after Shutdown: the delivered pairs also go to an EuRoC folder.
//
// The report
//   After Shutdown the heap is allowed again, so the report allocates its buffers from the
//   frame records: the per-stage latency percentiles (ComputeLatency), the trajectory
//   errors against ground truth over the frames that have it (ComputeTruthFigures), the
//   closure and the frame-to-frame steps (ComputeMotionFigures). The same figures become the
//   text summary on stdout (Print*), the JSON report line (FormatReportJson), and, with
//   output.write_report, out/report.json and out/report.svg (WriteReportFiles). The JSON
//   object is also the last stdout line, for scripts.
#include "firmware_like/app/run.hpp"

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

#include "common/alloc_guard.hpp"
#include "drivers/replay/playback.hpp"
#include "firmware_like/app/correction_report.hpp"
#include "firmware_like/app/recorder.hpp"
#include "firmware_like/app/text.hpp"
#include "firmware_like/report/report_plots.hpp"
#include "firmware_like/report/run_report.hpp"
#include "firmware_like/report/step_metrics.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::app {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

void InstallSignals() noexcept {
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: a blocking poll returns EINTR and the loop sees the flag
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// Signals, Init, the recorder, systemd notification, Arm. False (after saying why on
// stderr) when the App cannot be initialised, the recording cannot start, or the devices
// cannot start.
bool StartDevices(App* app, const AppConfig& config, const char* program, Recorder* recorder) noexcept {
  InstallSignals();
  ConfigError error;
  Status st = app->Init(config, &error);
  if (!st.ok()) {
    std::fprintf(stderr, "%s: init failed: %s\n", program, error.text[0] != '\0' ? error.text : st.message());
    return false;
  }
  // record.directory: the delivered pairs go to an EuRoC folder as well (recorder.hpp).
  if (config.record.directory[0] != '\0') {
    st = recorder->Start(config, &app->board());
    if (!st.ok()) {
      std::fprintf(stderr, "%s: cannot record to %s: %s%s%s\n", program, config.record.directory, st.key() ? st.key() : "",
                   st.key() ? ": " : "", st.message());
      return false;
    }
    app->SetRecorder(recorder);
  }
  // systemd (Type=notify, WatchdogSec=): READY=1 once the devices stream, WATCHDOG=1 from
  // the loop. A broken $NOTIFY_SOCKET is reported and the run goes on without it.
  static SdNotifier notifier;
  const Status ns = notifier.OpenFromEnvironment();
  if (!ns.ok()) std::fprintf(stderr, "%s: systemd notification off: %s\n", program, ns.message());
  st = app->Arm();
  if (!st.ok()) {
    app->SetRecorder(nullptr);
    std::fprintf(stderr, "%s: cannot start the devices: %s%s%s\n", program, st.key() ? st.key() : "",
                 st.key() ? ": " : "", st.message());
    return false;
  }
  if (notifier.enabled()) {
    if (!notifier.Ready().ok()) std::fprintf(stderr, "%s: sd_notify READY=1 failed\n", program);
    app->SetWatchdog(&notifier);
  }
  return true;
}

// ---- The figures of the report (after Shutdown: these allocate) ------------------------

constexpr int kStages = 3;  // front-end, estimator, the whole frame
const char* const kStageNames[kStages] = {"front-end", "estimator", "frame total"};
const char* const kStageKeys[kStages] = {"frontend", "estimator", "frame"};

struct LatencyFigures {
  double* ms[kStages] = {};  // per stage, one value per record [ms]
  double* scratch = nullptr;
  report::LatencyStats stats[kStages];
};

// Per-stage latency percentiles over the records.
void ComputeLatency(const FrameRecord* rec, std::size_t n, LatencyFigures* lf) noexcept {
  for (double*& l : lf->ms) l = new (std::nothrow) double[n + 1];
  lf->scratch = new (std::nothrow) double[n + 1];
  if (lf->ms[0] == nullptr || lf->ms[1] == nullptr || lf->ms[2] == nullptr || lf->scratch == nullptr) return;
  for (std::size_t i = 0; i < n; ++i) {
    lf->ms[0][i] = static_cast<double>(rec[i].frontend_ms);
    lf->ms[1][i] = static_cast<double>(rec[i].estimator_ms);
    lf->ms[2][i] = static_cast<double>(rec[i].total_ms);
  }
  for (int k = 0; k < kStages; ++k) (void)report::ComputeLatencyStats(lf->ms[k], n, lf->scratch, n + 1, &lf->stats[k]);
}

void FreeLatency(LatencyFigures* lf) noexcept {
  for (double* l : lf->ms) delete[] l;
  delete[] lf->scratch;
}

// The frames with ground truth (stamps, estimate, truth, degraded flags) and their errors.
struct TruthFigures {
  std::size_t m = 0;  // records with ground truth
  std::int64_t* t = nullptr;
  SE3* est = nullptr;
  SE3* gt = nullptr;
  std::uint8_t* degraded = nullptr;
  report::TrajectoryMetrics metrics;
  bool have_metrics = false;
};

// RPE over 10 m of path where the path allows (driving, the sim loop), else over 1 s.
void ChooseRpeSegments(double path_m, report::MetricsConfig* mc) noexcept {
  if (path_m >= 30.0) {
    mc->rpe.kind = report::SegmentKind::kDistance;
    mc->rpe.delta_m = 10.0;
  } else {
    mc->rpe.kind = report::SegmentKind::kTime;
    mc->rpe.delta_s = 1.0;
  }
}

// Copies the records that have ground truth into tf's arrays (all allocated).
void GatherTruth(const FrameRecord* rec, std::size_t n, TruthFigures* tf) noexcept {
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!rec[i].has_truth) continue;
    tf->t[k] = rec[i].t_ns;
    tf->est[k] = rec[i].T_wc;
    tf->gt[k] = rec[i].T_wc_truth;
    tf->degraded[k] = rec[i].quality == FrameQuality::kDegraded ? 1 : 0;
    ++k;
  }
}

// Ground-truth evaluation over the frames that have it (at least two).
void ComputeTruthFigures(const FrameRecord* rec, std::size_t n, const char* program, TruthFigures* tf) noexcept {
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) m += rec[i].has_truth ? 1 : 0;
  tf->m = m;
  tf->t = m >= 2 ? new (std::nothrow) std::int64_t[m] : nullptr;
  tf->est = m >= 2 ? new (std::nothrow) SE3[m] : nullptr;
  tf->gt = m >= 2 ? new (std::nothrow) SE3[m] : nullptr;
  tf->degraded = m >= 2 ? new (std::nothrow) std::uint8_t[m] : nullptr;
  if (m < 2) return;
  double* scratch = new (std::nothrow) double[report::MetricsScratchSize(m)];
  if (tf->t != nullptr && tf->est != nullptr && tf->gt != nullptr && tf->degraded != nullptr && scratch != nullptr) {
    GatherTruth(rec, n, tf);
    report::TrajectorySpan span{tf->t, tf->est, tf->gt, m};
    report::MetricsConfig mc;
    ChooseRpeSegments(report::PathLength(tf->gt, m), &mc);
    const Status ms = report::ComputeTrajectoryMetrics(span, mc, scratch, report::MetricsScratchSize(m), &tf->metrics);
    if (ms.ok()) {
      tf->have_metrics = true;
    } else {
      std::fprintf(stderr, "%s: evaluation: %s%s%s (index %d)\n", program, ms.key() ? ms.key() : "",
                   ms.key() ? ": " : "", ms.message(), ms.index());
    }
  }
  delete[] scratch;
}

void FreeTruth(TruthFigures* tf) noexcept {
  delete[] tf->t;
  delete[] tf->est;
  delete[] tf->gt;
  delete[] tf->degraded;
}

struct MotionFigures {
  report::ClosureResult closure;
  report::StepStats steps;
};

// The closure of the estimate over every recorded frame (no ground truth needed), and the
// steps between consecutive records that both have ground truth: exactly the step columns
// of frames.csv. After the loop: allocates.
MotionFigures ComputeMotionFigures(const FrameRecord* rec, std::size_t n) noexcept {
  MotionFigures mf;
  SE3* poses = n > 0 ? new (std::nothrow) SE3[n] : nullptr;
  report::StepError* steps = n > 0 ? new (std::nothrow) report::StepError[n] : nullptr;
  double* scratch = n > 0 ? new (std::nothrow) double[n] : nullptr;
  if (poses != nullptr && steps != nullptr && scratch != nullptr) {
    std::size_t k = 0;
    for (std::size_t i = 0; i < n; ++i) {
      poses[i] = rec[i].T_wc;
      if (i == 0 || !rec[i].has_truth || !rec[i - 1].has_truth) continue;
      steps[k++] = report::ComputeStepError(rec[i - 1].T_wc, rec[i].T_wc, rec[i - 1].T_wc_truth, rec[i].T_wc_truth,
                                            report::StepConfig{});
    }
    if (!report::ComputeClosure(poses, n, &mf.closure).ok()) mf.closure = report::ClosureResult{};
    if (!report::SummariseSteps(steps, k, scratch, n, &mf.steps).ok()) mf.steps = report::StepStats{};
  }
  delete[] poses;
  delete[] steps;
  delete[] scratch;
  return mf;
}

// Everything the summary, the JSON line and the report page are made of.
struct ReportFigures {
  const LoopHealth* h = nullptr;
  const WindowHealth* w = nullptr;
  std::size_t n = 0;  // records
  RunFigures f;
  LatencyFigures latency;
  TruthFigures truth;
  MotionFigures motion;
  const char* mode = "";
  CorrectionFigures corr;  // loop_closure.enabled
};

// The loop's figures RunApplication hands back, read before the report allocates.
void FillLoopFigures(const App& app, RunEnd end, ReportFigures* r) noexcept {
  RunFigures& f = r->f;
  f.end = end;
  f.frames = r->h->frames;
  f.keyframes = r->w->keyframes;
  f.deadline_misses = r->h->deadline_misses;
  f.allocs_after_init = app.allocations_after_init();
}

// The report's figures RunApplication hands back: latency, motion, trajectory errors.
void FillReportFigures(ReportFigures* r) noexcept {
  RunFigures& f = r->f;
  const report::LatencyStats& frame = r->latency.stats[2];
  f.frame_ms_p50 = frame.p50;
  f.frame_ms_p99 = frame.p99;
  f.frame_ms_max = frame.max;
  const MotionFigures& motion = r->motion;
  f.closure_pct = motion.closure.measured ? motion.closure.pct : report::kNotMeasured;
  f.step_ratio_mean = motion.steps.ratio_steps > 0 ? motion.steps.ratio_mean : report::kNotMeasured;
  f.step_ratio_median = motion.steps.ratio_steps > 0 ? motion.steps.ratio_median : report::kNotMeasured;
  f.step_rot_err_mean_deg = motion.steps.steps > 0 ? motion.steps.rot_err_mean_deg : report::kNotMeasured;
  if (r->truth.have_metrics) {
    const report::TrajectoryMetrics& metrics = r->truth.metrics;
    f.has_truth = true;
    f.path_length_m = metrics.path_length_m;
    f.ate_rmse_m = metrics.ate.rmse_m;
    f.rpe_trans_pct = metrics.rpe.trans_pct;
    f.drift_pct = metrics.drift.trans_pct;
    const bool kitti = metrics.kitti.segments > 0;
    f.t_err_pct = kitti ? metrics.kitti.trans_pct : report::kNotMeasured;
    f.r_err_deg_per_100m = kitti ? 100.0 * metrics.kitti.rot_deg_per_m : report::kNotMeasured;
  }
}

// ---- The text summary -------------------------------------------------------------------

using U = unsigned long long;

void PrintMotionFigures(const MotionFigures& mf) noexcept {
  if (mf.closure.measured) {
    std::printf("closure %.2f%% (%.3f m from the start after %.2f m of estimated path)", mf.closure.pct,
                mf.closure.distance_m, mf.closure.path_length_m);
  } else {
    std::printf("closure not measured (no estimated motion)");
  }
  if (mf.steps.steps > 0) {
    std::printf("; steps against ground truth: rotation error mean %.3f deg over %zu", mf.steps.rot_err_mean_deg,
                mf.steps.steps);
    if (mf.steps.ratio_steps > 0) {
      std::printf(", translation ratio mean %.3f median %.3f over %zu (true step >= %.2f m)", mf.steps.ratio_mean,
                  mf.steps.ratio_median, mf.steps.ratio_steps, report::StepConfig{}.min_true_step_m);
    } else {
      std::printf(", no translation ratio (every true step < %.2f m)", report::StepConfig{}.min_true_step_m);
    }
  }
  std::printf("\n");
}

// The heading, the frame counts and the errors against ground truth.
void PrintTrajectorySummary(const char* program, const char* board, const ReportFigures& r) noexcept {
  const LoopHealth& h = *r.h;
  std::printf("\n== %s report (%s, mode %s, ended: %s) ==\n", program, board, r.mode, RunEndName(r.f.end));
  std::printf("frames %llu (pairs %llu, dropped late %llu, drained %llu), keyframes %llu, degraded %llu, re-initialisations %llu\n",
              static_cast<U>(h.frames), static_cast<U>(h.pairs), static_cast<U>(h.dropped_late),
              static_cast<U>(h.drained), static_cast<U>(r.w->keyframes), static_cast<U>(h.degraded),
              static_cast<U>(h.reinitialisations));
  if (r.truth.have_metrics) {
    const report::TrajectoryMetrics& metrics = r.truth.metrics;
    std::printf("ATE RMSE %.4f m over %.2f m of path (%.2f%%), unaligned %.4f m; RPE %.3f m / %.2f%% over %s; drift %.2f%%\n",
                metrics.ate.rmse_m, metrics.path_length_m,
                metrics.path_length_m > 0 ? 100.0 * metrics.ate.rmse_m / metrics.path_length_m : 0.0,
                metrics.ate.unaligned_rmse_m, metrics.rpe.trans_rmse_m, metrics.rpe.trans_pct,
                metrics.rpe.kind == report::SegmentKind::kTime ? "1 s" : "10 m", metrics.drift.trans_pct);
    if (metrics.kitti.segments > 0) {
      std::printf("KITTI sub-sequences (100..800 m): t_err %.2f%%, r_err %.3f deg/100m over %zu segments\n",
                  r.f.t_err_pct, r.f.r_err_deg_per_100m, metrics.kitti.segments);
    } else {
      std::printf("KITTI sub-sequences (100..800 m): none, the path has no 100 m segment\n");
    }
  } else {
    std::printf("no ground truth: no trajectory errors\n");
  }
  PrintMotionFigures(r.motion);
}

// Latency, deadlines, camera and sync counters, scheduling, trigger and capture.
void PrintDeviceSummary(const App& app, const AppConfig& config, const ReportFigures& r, const hal::CameraStats& cs,
                        const DeviceCounters& dc) noexcept {
  const LoopHealth& h = *r.h;
  std::printf("latency [ms] (budget %.1f):", app.budget_ms());
  for (int k = 0; k < kStages; ++k) {
    const report::LatencyStats& s = r.latency.stats[k];
    std::printf("  %s p50 %.2f p99 %.2f max %.2f;", kStageNames[k], s.p50, s.p99, s.max);
  }
  std::printf("\ndeadline misses %llu; camera: timeouts %llu, device lost %llu, errors %llu, restarts %llu; front-end errors %llu\n",
              static_cast<U>(h.deadline_misses), static_cast<U>(h.timeouts), static_cast<U>(h.device_lost),
              static_cast<U>(h.camera_errors), static_cast<U>(h.camera_restarts), static_cast<U>(h.frontend_errors));
  std::printf("sync: pairs %llu, dropped left %llu, right %llu, both %llu; unmatched left %llu, right %llu\n",
              static_cast<U>(cs.sync.pairs), static_cast<U>(cs.sync.dropped_left), static_cast<U>(cs.sync.dropped_right),
              static_cast<U>(cs.sync.dropped_both), static_cast<U>(cs.sync.left.unmatched),
              static_cast<U>(cs.sync.right.unmatched));
  std::printf("scheduling: loop SCHED_FIFO %s", config.loop.realtime_priority > 0
                                                     ? (app.realtime_scheduling() ? "granted" : "refused")
                                                     : "not asked");
  if (dc.has_trigger) {
    std::printf("; trigger thread SCHED_FIFO %s\n", dc.trigger.realtime_scheduling ? "granted" : "refused");
    std::printf("trigger: pulses %llu, record overruns %llu, late (skipped) %llu, line errors %llu\n",
                static_cast<U>(dc.trigger.pulses_issued), static_cast<U>(dc.trigger.records_overrun),
                static_cast<U>(dc.trigger.deadlines_missed), static_cast<U>(dc.trigger.line_errors));
  } else {
    std::printf("; no trigger line\n");
  }
  if (dc.has_capture) {
    std::printf("capture: buffers %llu, error buffers %llu, non-monotonic stamps %llu, conversion errors %llu, "
                "stream restarts %llu, reopen attempts %llu; frame rate %s\n",
                static_cast<U>(dc.buffers_dequeued), static_cast<U>(dc.error_buffers),
                static_cast<U>(dc.non_monotonic_stamps), static_cast<U>(dc.conversion_errors),
                static_cast<U>(dc.stream_restarts), static_cast<U>(dc.reopen_attempts),
                dc.frame_rate_set ? "set" : "the device's own");
  }
}

// The estimator's counters and the heap after init (with the call sites of any violation).
void PrintEstimatorSummary(const App& app, const ReportFigures& r) noexcept {
  const WindowHealth& w = *r.w;
  std::printf("estimator: outliers %llu, evicted %llu, refused %llu, marginalizations %llu, solver deadline %llu, "
              "failures %llu, motion gate %llu\n",
              static_cast<U>(w.outliers_removed + w.tracking_outliers), static_cast<U>(w.landmarks_evicted),
              static_cast<U>(w.landmarks_refused), static_cast<U>(w.marginalizations),
              static_cast<U>(w.solver_deadline), static_cast<U>(w.solver_failures),
              static_cast<U>(w.motion_gate_frames));
  const frontend::FrontendCounters& fc = app.frontend_health().totals;
  std::printf("front-end map tracking: stored %llu, searched %llu, matched %llu, re-found %llu, rejected %llu, "
              "evicted %llu, dropped %llu\n",
              static_cast<U>(fc.map_stored), static_cast<U>(fc.map_searched), static_cast<U>(fc.map_matched),
              static_cast<U>(fc.map_refound), static_cast<U>(fc.map_rejected), static_cast<U>(fc.map_evicted),
              static_cast<U>(fc.map_dropped));
  std::printf("front-end anchored refinement: refined %llu, renewed %llu\n", static_cast<U>(fc.anchor_refined),
              static_cast<U>(fc.anchor_renewed));
  std::printf("heap allocations after init: %llu (guard violations %llu)\n", static_cast<U>(r.f.allocs_after_init),
              static_cast<U>(app.violations_after_init()));
  if (app.violations_after_init() > 0) {
    const void* callers[16];
    const std::size_t nc = alloc_guard::RecordedCallers(callers, 16);
    std::printf("allocation call sites (addr2line -e <binary>):");
    for (std::size_t i = 0; i < nc; ++i) std::printf(" %p", callers[i]);
    std::printf("\n");
  }
}

// ---- The JSON report line ---------------------------------------------------------------

// The figures of the motion and the playback, appended to the report line.
void AddMotionFields(const MotionFigures& mf, const AppConfig& config, report::JsonFields* x) noexcept {
  const double nm = report::kNotMeasured;
  x->Number("closure_pct", mf.closure.measured ? mf.closure.pct : nm)
      .Number("step_ratio_mean", mf.steps.ratio_steps > 0 ? mf.steps.ratio_mean : nm)
      .Number("step_ratio_median", mf.steps.ratio_steps > 0 ? mf.steps.ratio_median : nm)
      .Number("step_rot_err_mean_deg", mf.steps.steps > 0 ? mf.steps.rot_err_mean_deg : nm);
  if (config.board != BoardKind::kReplay) return;
  const ReplayBoardConfig& p = config.replay;
  x->BeginObject("playback")
      .Unsigned("stride", p.stride)
      .Unsigned("start", p.start)
      .String("order", drivers::PlaybackOrderName(static_cast<drivers::PlaybackOrder>(p.order)))
      .Number("gain", p.gain)
      .EndObject();
}

// The loop's figures: board, end, per-stage latency, sync, scheduling.
void AddLoopFields(const App& app, const AppConfig& config, const ReportFigures& r, const hal::CameraStats& cs,
                   report::JsonFields* x) noexcept {
  const LoopHealth& h = *r.h;
  x->String("board", BoardName(config.board))
      .String("ended", RunEndName(r.f.end))
      .Unsigned("dropped_late", h.dropped_late)
      .Unsigned("degraded", h.degraded)
      .Unsigned("reinitialisations", h.reinitialisations)
      .Number("budget_ms", app.budget_ms())
      .BeginObject("stages_ms");
  for (int k = 0; k < kStages; ++k) {
    const report::LatencyStats& s = r.latency.stats[k];
    x->BeginObject(kStageKeys[k])
        .Number("p50", s.p50)
        .Number("p99", s.p99)
        .Number("p999", s.p999)
        .Number("max", s.max)
        .EndObject();
  }
  x->EndObject()
      .BeginObject("sync")
      .Unsigned("pairs", cs.sync.pairs)
      .Unsigned("dropped_left", cs.sync.dropped_left)
      .Unsigned("dropped_right", cs.sync.dropped_right)
      .Unsigned("dropped_both", cs.sync.dropped_both)
      .Unsigned("unmatched_left", cs.sync.left.unmatched)
      .Unsigned("unmatched_right", cs.sync.right.unmatched)
      .EndObject()
      .Bool("loop_realtime_scheduling", app.realtime_scheduling());
  // The front-end's map tracking (docs/frontend.md, "Map tracking").
  const frontend::FrontendCounters& fc = app.frontend_health().totals;
  x->BeginObject("frontend_map")
      .Unsigned("stored", fc.map_stored)
      .Unsigned("searched", fc.map_searched)
      .Unsigned("matched", fc.map_matched)
      .Unsigned("refound", fc.map_refound)
      .Unsigned("rejected", fc.map_rejected)
      .Unsigned("evicted", fc.map_evicted)
      .Unsigned("dropped", fc.map_dropped)
      .Unsigned("cap_frames", fc.map_cap_frames)
      .EndObject();
}

// The trigger line's and the capture's counters, where the board has them.
void AddDeviceFields(const DeviceCounters& dc, report::JsonFields* x) noexcept {
  if (dc.has_trigger) {
    x->BeginObject("trigger")
        .Unsigned("pulses", dc.trigger.pulses_issued)
        .Unsigned("records_overrun", dc.trigger.records_overrun)
        .Unsigned("deadlines_missed", dc.trigger.deadlines_missed)
        .Unsigned("line_errors", dc.trigger.line_errors)
        .Bool("realtime_scheduling", dc.trigger.realtime_scheduling)
        .EndObject();
  }
  if (dc.has_capture) {
    x->BeginObject("capture")
        .Unsigned("buffers_dequeued", dc.buffers_dequeued)
        .Unsigned("error_buffers", dc.error_buffers)
        .Unsigned("non_monotonic_stamps", dc.non_monotonic_stamps)
        .Unsigned("conversion_errors", dc.conversion_errors)
        .Unsigned("stream_restarts", dc.stream_restarts)
        .Unsigned("reopen_attempts", dc.reopen_attempts)
        .Bool("frame_rate_set", dc.frame_rate_set)
        .EndObject();
  }
}

// The run report's fixed fields.
void FillRunReport(const ReportFigures& r, report::RunReport* rr) noexcept {
  rr->frames = r.f.frames;
  rr->keyframes = r.f.keyframes;
  if (r.truth.have_metrics) report::SetTrajectoryFields(r.truth.metrics, rr);
  report::SetLatencyFields(r.latency.stats[2], rr);
  rr->deadline_misses = r.f.deadline_misses;
  rr->allocs_after_init = r.f.allocs_after_init;
  rr->mode = r.mode;
}

// What the recorder wrote, dropped and why it ended, appended to the report line.
void AddRecordingFields(const Recorder& recorder, report::JsonFields* x) noexcept {
  if (!recorder.started()) return;
  const drivers::PairRecorderStats rs = recorder.stats();
  x->BeginObject("recording")
      .String("ended", drivers::RecordEndName(recorder.end()))
      .Unsigned("written", rs.written)
      .Unsigned("dropped_oldest", rs.dropped_oldest)
      .Unsigned("not_recorded", rs.not_recorded)
      .EndObject();
}

// The report line: the run report's fields, then the loop's, the devices', the motion's and
// the recording's.
void FormatReportJson(const App& app, const AppConfig& config, const ReportFigures& r, const hal::CameraStats& cs,
                      const DeviceCounters& dc, const report::RunReport& rr, const Recorder& recorder, char* json,
                      std::size_t size) noexcept {
  char extra_buf[3584];
  report::JsonFields extra(extra_buf, sizeof(extra_buf));
  AddLoopFields(app, config, r, cs, &extra);
  AddDeviceFields(dc, &extra);
  AddMotionFields(r.motion, config, &extra);
  AddRecordingFields(recorder, &extra);
  AddCorrectionFields(app, r.corr, &extra);
  (void)report::FormatRunReportJson(rr, extra.c_str(), json, size);
}

// out/report.json and out/report.svg (trajectory top view, latency histogram).
void WriteReportFiles(const App& app, const AppConfig& config, const char* program, const ReportFigures& r,
                      const report::RunReport& rr, const char* json) noexcept {
  char path[sizeof(Path) + 32];
  FormatTo(path, sizeof(path), "%s/report.json", config.output.directory);
  if (std::FILE* jf = std::fopen(path, "w")) {
    std::fprintf(jf, "%s\n", json);
    std::fclose(jf);
  }
  const TruthFigures& tf = r.truth;
  report::ReportPageInput page;
  page.trajectory.est = tf.have_metrics ? tf.est : nullptr;
  page.trajectory.gt = tf.have_metrics ? tf.gt : nullptr;
  page.trajectory.degraded = tf.have_metrics ? tf.degraded : nullptr;
  page.trajectory.n = tf.have_metrics ? tf.m : 0;
  if (tf.have_metrics) page.trajectory.T_gt_est = tf.metrics.alignment.T_gt_est;
  page.trajectory.loops = r.corr.loop_pairs;
  page.trajectory.n_loops = r.corr.n_loop_pairs;
  // KITTI's world is its first camera (y down, z forward): the ground plane is x-z.
  page.trajectory_options.plane = config.board == BoardKind::kReplay && config.replay.kitti ? report::PlotPlane::kXZ
                                                                                            : report::PlotPlane::kXY;
  page.frame_ms = r.latency.ms[2];
  page.n_frames = r.latency.ms[2] != nullptr ? r.n : 0;
  page.latency = r.latency.stats[2];
  page.histogram_options.budget_ms = app.budget_ms();
  page.report = &rr;
  FormatTo(path, sizeof(path), "%s/report.svg", config.output.directory);
  const Status ps = report::WriteReportPage(path, page);
  if (!ps.ok()) std::fprintf(stderr, "%s: %s: %s\n", program, path, ps.message());
  std::printf("wrote %s/trajectory.tum, frames.csv, report.json, report.svg\n", config.output.directory);
}

}  // namespace

int RunApplication(App* app, const AppConfig& config, const char* program, RunFigures* figures) noexcept {
  Recorder recorder;
  if (!StartDevices(app, config, program, &recorder)) return 1;
  const RunEnd end = app->Run(&g_stop);
  const Status stop = app->Shutdown();
  if (!stop.ok()) std::fprintf(stderr, "%s: stopping the devices: %s\n", program, stop.message());
  char record_end[1400] = "";
  if (recorder.started()) {
    (void)recorder.Stop();  // its failure, if any, is in the end line
    app->SetRecorder(nullptr);
    recorder.FormatEnd(record_end, sizeof(record_end));
  }

  // ---- The report: after Shutdown, the heap is allowed again.
  ReportFigures r;
  r.h = &app->health();
  r.w = &app->estimator_health();
  r.n = app->record_count();
  const FrameRecord* rec = app->records();
  FillLoopFigures(*app, end, &r);
  ComputeLatency(rec, r.n, &r.latency);
  ComputeTruthFigures(rec, r.n, program, &r.truth);
  r.motion = ComputeMotionFigures(rec, r.n);
  ComputeCorrectionFigures(*app, r.truth.t, r.truth.have_metrics ? r.truth.m : 0, &r.corr);
  FillReportFigures(&r);
  r.mode = config.window.mode == WindowMode::kFixed ? "fixed" : "marginalize";
  const hal::CameraStats cs = app->board().camera().Stats();
  const DeviceCounters dc = app->board().device_counters();

  PrintTrajectorySummary(program, app->board().description(), r);
  PrintDeviceSummary(*app, config, r, cs, dc);
  PrintEstimatorSummary(*app, r);
  PrintCorrectionSummary(*app, r.corr);
  if (record_end[0] != '\0') std::printf("%s\n", record_end);
  report::RunReport rr;
  FillRunReport(r, &rr);
  char json[5120];
  FormatReportJson(*app, config, r, cs, dc, rr, recorder, json, sizeof(json));
  if (config.output.write_report) WriteReportFiles(*app, config, program, r, rr, json);
  std::printf("%s\n", json);
  std::fflush(stdout);
  FreeTruth(&r.truth);
  FreeCorrectionFigures(&r.corr);
  FreeLatency(&r.latency);
  if (figures != nullptr) *figures = r.f;
  return 0;
}

}  // namespace swba::app
