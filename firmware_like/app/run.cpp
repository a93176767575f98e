#include "firmware_like/app/run.hpp"

#include <signal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>

#include "common/alloc_guard.hpp"
#include "drivers/replay/playback.hpp"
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

}  // namespace

int RunApplication(App* app, const AppConfig& config, const char* program, RunFigures* figures) noexcept {
  InstallSignals();
  ConfigError error;
  Status st = app->Init(config, &error);
  if (!st.ok()) {
    std::fprintf(stderr, "%s: init failed: %s\n", program, error.text[0] != '\0' ? error.text : st.message());
    return 1;
  }
  // record.directory: the delivered pairs go to an EuRoC folder as well (recorder.hpp).
  Recorder recorder;
  if (config.record.directory[0] != '\0') {
    st = recorder.Start(config, &app->board());
    if (!st.ok()) {
      std::fprintf(stderr, "%s: cannot record to %s: %s%s%s\n", program, config.record.directory, st.key() ? st.key() : "",
                   st.key() ? ": " : "", st.message());
      return 1;
    }
    app->SetRecorder(&recorder);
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
    return 1;
  }
  if (notifier.enabled()) {
    if (!notifier.Ready().ok()) std::fprintf(stderr, "%s: sd_notify READY=1 failed\n", program);
    app->SetWatchdog(&notifier);
  }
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
  const LoopHealth& h = app->health();
  const WindowHealth& w = app->estimator_health();
  const std::size_t n = app->record_count();
  const FrameRecord* rec = app->records();
  RunFigures f;
  f.end = end;
  f.frames = h.frames;
  f.keyframes = w.keyframes;
  f.deadline_misses = h.deadline_misses;
  f.allocs_after_init = app->allocations_after_init();

  // Per-stage latency: front-end, estimator, the whole frame.
  double* lat[3] = {new (std::nothrow) double[n + 1], new (std::nothrow) double[n + 1], new (std::nothrow) double[n + 1]};
  double* lat_scratch = new (std::nothrow) double[n + 1];
  report::LatencyStats stats[3];
  const char* stage_names[3] = {"front-end", "estimator", "frame total"};
  if (lat[0] != nullptr && lat[1] != nullptr && lat[2] != nullptr && lat_scratch != nullptr) {
    for (std::size_t i = 0; i < n; ++i) {
      lat[0][i] = static_cast<double>(rec[i].frontend_ms);
      lat[1][i] = static_cast<double>(rec[i].estimator_ms);
      lat[2][i] = static_cast<double>(rec[i].total_ms);
    }
    for (int k = 0; k < 3; ++k) (void)report::ComputeLatencyStats(lat[k], n, lat_scratch, n + 1, &stats[k]);
  }
  f.frame_ms_p50 = stats[2].p50;
  f.frame_ms_p99 = stats[2].p99;
  f.frame_ms_max = stats[2].max;

  // Ground-truth evaluation over the frames that have it.
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) m += rec[i].has_truth ? 1 : 0;
  report::TrajectoryMetrics metrics;
  bool have_metrics = false;
  std::int64_t* t = m >= 2 ? new (std::nothrow) std::int64_t[m] : nullptr;
  SE3* est = m >= 2 ? new (std::nothrow) SE3[m] : nullptr;
  SE3* gt = m >= 2 ? new (std::nothrow) SE3[m] : nullptr;
  std::uint8_t* degraded = m >= 2 ? new (std::nothrow) std::uint8_t[m] : nullptr;
  if (m >= 2) {
    double* scratch = new (std::nothrow) double[report::MetricsScratchSize(m)];
    if (t != nullptr && est != nullptr && gt != nullptr && degraded != nullptr && scratch != nullptr) {
      std::size_t k = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (!rec[i].has_truth) continue;
        t[k] = rec[i].t_ns;
        est[k] = rec[i].T_wc;
        gt[k] = rec[i].T_wc_truth;
        degraded[k] = rec[i].quality == FrameQuality::kDegraded ? 1 : 0;
        ++k;
      }
      report::TrajectorySpan span{t, est, gt, m};
      report::MetricsConfig mc;
      const double path = report::PathLength(gt, m);
      // RPE over 10 m of path where the path allows (driving, the sim loop), else over 1 s.
      if (path >= 30.0) {
        mc.rpe.kind = report::SegmentKind::kDistance;
        mc.rpe.delta_m = 10.0;
      } else {
        mc.rpe.kind = report::SegmentKind::kTime;
        mc.rpe.delta_s = 1.0;
      }
      const Status ms = report::ComputeTrajectoryMetrics(span, mc, scratch, report::MetricsScratchSize(m), &metrics);
      if (ms.ok()) {
        have_metrics = true;
      } else {
        std::fprintf(stderr, "%s: evaluation: %s%s%s (index %d)\n", program, ms.key() ? ms.key() : "",
                     ms.key() ? ": " : "", ms.message(), ms.index());
      }
    }
    delete[] scratch;
  }
  const MotionFigures motion = ComputeMotionFigures(rec, n);
  f.closure_pct = motion.closure.measured ? motion.closure.pct : report::kNotMeasured;
  f.step_ratio_mean = motion.steps.ratio_steps > 0 ? motion.steps.ratio_mean : report::kNotMeasured;
  f.step_ratio_median = motion.steps.ratio_steps > 0 ? motion.steps.ratio_median : report::kNotMeasured;
  f.step_rot_err_mean_deg = motion.steps.steps > 0 ? motion.steps.rot_err_mean_deg : report::kNotMeasured;
  if (have_metrics) {
    f.has_truth = true;
    f.path_length_m = metrics.path_length_m;
    f.ate_rmse_m = metrics.ate.rmse_m;
    f.rpe_trans_pct = metrics.rpe.trans_pct;
    f.drift_pct = metrics.drift.trans_pct;
    const bool kitti = metrics.kitti.segments > 0;
    f.t_err_pct = kitti ? metrics.kitti.trans_pct : report::kNotMeasured;
    f.r_err_deg_per_100m = kitti ? 100.0 * metrics.kitti.rot_deg_per_m : report::kNotMeasured;
  }

  // ---- Text summary.
  const hal::CameraStats cs = app->board().camera().Stats();
  const char* mode = config.window.mode == WindowMode::kFixed ? "fixed" : "marginalize";
  std::printf("\n== %s report (%s, mode %s, ended: %s) ==\n", program, app->board().description(), mode, RunEndName(end));
  std::printf("frames %llu (pairs %llu, dropped late %llu, drained %llu), keyframes %llu, degraded %llu, re-initialisations %llu\n",
              static_cast<unsigned long long>(h.frames), static_cast<unsigned long long>(h.pairs),
              static_cast<unsigned long long>(h.dropped_late), static_cast<unsigned long long>(h.drained),
              static_cast<unsigned long long>(w.keyframes), static_cast<unsigned long long>(h.degraded),
              static_cast<unsigned long long>(h.reinitialisations));
  if (have_metrics) {
    std::printf("ATE RMSE %.4f m over %.2f m of path (%.2f%%), unaligned %.4f m; RPE %.3f m / %.2f%% over %s; drift %.2f%%\n",
                metrics.ate.rmse_m, metrics.path_length_m,
                metrics.path_length_m > 0 ? 100.0 * metrics.ate.rmse_m / metrics.path_length_m : 0.0,
                metrics.ate.unaligned_rmse_m, metrics.rpe.trans_rmse_m, metrics.rpe.trans_pct,
                metrics.rpe.kind == report::SegmentKind::kTime ? "1 s" : "10 m", metrics.drift.trans_pct);
    if (metrics.kitti.segments > 0) {
      std::printf("KITTI sub-sequences (100..800 m): t_err %.2f%%, r_err %.3f deg/100m over %zu segments\n",
                  f.t_err_pct, f.r_err_deg_per_100m, metrics.kitti.segments);
    } else {
      std::printf("KITTI sub-sequences (100..800 m): none, the path has no 100 m segment\n");
    }
  } else {
    std::printf("no ground truth: no trajectory errors\n");
  }
  PrintMotionFigures(motion);
  std::printf("latency [ms] (budget %.1f):", app->budget_ms());
  for (int k = 0; k < 3; ++k) {
    std::printf("  %s p50 %.2f p99 %.2f max %.2f;", stage_names[k], stats[k].p50, stats[k].p99, stats[k].max);
  }
  std::printf("\ndeadline misses %llu; camera: timeouts %llu, device lost %llu, errors %llu, restarts %llu; front-end errors %llu\n",
              static_cast<unsigned long long>(h.deadline_misses), static_cast<unsigned long long>(h.timeouts),
              static_cast<unsigned long long>(h.device_lost), static_cast<unsigned long long>(h.camera_errors),
              static_cast<unsigned long long>(h.camera_restarts), static_cast<unsigned long long>(h.frontend_errors));
  const DeviceCounters dc = app->board().device_counters();
  using U = unsigned long long;
  std::printf("sync: pairs %llu, dropped left %llu, right %llu, both %llu; unmatched left %llu, right %llu\n",
              static_cast<U>(cs.sync.pairs), static_cast<U>(cs.sync.dropped_left), static_cast<U>(cs.sync.dropped_right),
              static_cast<U>(cs.sync.dropped_both), static_cast<U>(cs.sync.left.unmatched),
              static_cast<U>(cs.sync.right.unmatched));
  std::printf("scheduling: loop SCHED_FIFO %s", config.loop.realtime_priority > 0
                                                     ? (app->realtime_scheduling() ? "granted" : "refused")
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
  std::printf("estimator: outliers %llu, evicted %llu, refused %llu, marginalizations %llu, solver deadline %llu, "
              "failures %llu, motion gate %llu\n",
              static_cast<unsigned long long>(w.outliers_removed + w.tracking_outliers),
              static_cast<unsigned long long>(w.landmarks_evicted), static_cast<unsigned long long>(w.landmarks_refused),
              static_cast<unsigned long long>(w.marginalizations),
              static_cast<unsigned long long>(w.solver_deadline), static_cast<unsigned long long>(w.solver_failures),
              static_cast<unsigned long long>(w.motion_gate_frames));
  if (record_end[0] != '\0') std::printf("%s\n", record_end);
  std::printf("heap allocations after init: %llu (guard violations %llu)\n",
              static_cast<unsigned long long>(f.allocs_after_init),
              static_cast<unsigned long long>(app->violations_after_init()));
  if (app->violations_after_init() > 0) {
    const void* callers[16];
    const std::size_t nc = alloc_guard::RecordedCallers(callers, 16);
    std::printf("allocation call sites (addr2line -e <binary>):");
    for (std::size_t i = 0; i < nc; ++i) std::printf(" %p", callers[i]);
    std::printf("\n");
  }
  report::RunReport rr;
  rr.frames = f.frames;
  rr.keyframes = f.keyframes;
  if (have_metrics) report::SetTrajectoryFields(metrics, &rr);
  report::SetLatencyFields(stats[2], &rr);
  rr.deadline_misses = f.deadline_misses;
  rr.allocs_after_init = f.allocs_after_init;
  rr.mode = mode;
  char extra_buf[2560];
  report::JsonFields extra(extra_buf, sizeof(extra_buf));
  extra.String("board", BoardName(config.board))
      .String("ended", RunEndName(end))
      .Unsigned("dropped_late", h.dropped_late)
      .Unsigned("degraded", h.degraded)
      .Unsigned("reinitialisations", h.reinitialisations)
      .Number("budget_ms", app->budget_ms())
      .BeginObject("stages_ms");
  for (int k = 0; k < 3; ++k) {
    extra.BeginObject(k == 0 ? "frontend" : k == 1 ? "estimator" : "frame")
        .Number("p50", stats[k].p50)
        .Number("p99", stats[k].p99)
        .Number("p999", stats[k].p999)
        .Number("max", stats[k].max)
        .EndObject();
  }
  extra.EndObject()
      .BeginObject("sync")
      .Unsigned("pairs", cs.sync.pairs)
      .Unsigned("dropped_left", cs.sync.dropped_left)
      .Unsigned("dropped_right", cs.sync.dropped_right)
      .Unsigned("dropped_both", cs.sync.dropped_both)
      .Unsigned("unmatched_left", cs.sync.left.unmatched)
      .Unsigned("unmatched_right", cs.sync.right.unmatched)
      .EndObject()
      .Bool("loop_realtime_scheduling", app->realtime_scheduling());
  if (dc.has_trigger) {
    extra.BeginObject("trigger")
        .Unsigned("pulses", dc.trigger.pulses_issued)
        .Unsigned("records_overrun", dc.trigger.records_overrun)
        .Unsigned("deadlines_missed", dc.trigger.deadlines_missed)
        .Unsigned("line_errors", dc.trigger.line_errors)
        .Bool("realtime_scheduling", dc.trigger.realtime_scheduling)
        .EndObject();
  }
  if (dc.has_capture) {
    extra.BeginObject("capture")
        .Unsigned("buffers_dequeued", dc.buffers_dequeued)
        .Unsigned("error_buffers", dc.error_buffers)
        .Unsigned("non_monotonic_stamps", dc.non_monotonic_stamps)
        .Unsigned("conversion_errors", dc.conversion_errors)
        .Unsigned("stream_restarts", dc.stream_restarts)
        .Unsigned("reopen_attempts", dc.reopen_attempts)
        .Bool("frame_rate_set", dc.frame_rate_set)
        .EndObject();
  }
  AddMotionFields(motion, config, &extra);
  if (recorder.started()) {
    const drivers::PairRecorderStats rs = recorder.stats();
    extra.BeginObject("recording")
        .String("ended", drivers::RecordEndName(recorder.end()))
        .Unsigned("written", rs.written)
        .Unsigned("dropped_oldest", rs.dropped_oldest)
        .Unsigned("not_recorded", rs.not_recorded)
        .EndObject();
  }
  char json[4096];
  (void)report::FormatRunReportJson(rr, extra.c_str(), json, sizeof(json));
  if (config.output.write_report) {
    char path[sizeof(Path) + 32];
    FormatTo(path, sizeof(path), "%s/report.json", config.output.directory);
    if (std::FILE* jf = std::fopen(path, "w")) {
      std::fprintf(jf, "%s\n", json);
      std::fclose(jf);
    }
    report::ReportPageInput page;
    page.trajectory.est = have_metrics ? est : nullptr;
    page.trajectory.gt = have_metrics ? gt : nullptr;
    page.trajectory.degraded = have_metrics ? degraded : nullptr;
    page.trajectory.n = have_metrics ? m : 0;
    if (have_metrics) page.trajectory.T_gt_est = metrics.alignment.T_gt_est;
    // KITTI's world is its first camera (y down, z forward): the ground plane is x-z.
    page.trajectory_options.plane = config.board == BoardKind::kReplay && config.replay.kitti ? report::PlotPlane::kXZ
                                                                                              : report::PlotPlane::kXY;
    page.frame_ms = lat[2];
    page.n_frames = lat[2] != nullptr ? n : 0;
    page.latency = stats[2];
    page.histogram_options.budget_ms = app->budget_ms();
    page.report = &rr;
    FormatTo(path, sizeof(path), "%s/report.svg", config.output.directory);
    const Status ps = report::WriteReportPage(path, page);
    if (!ps.ok()) std::fprintf(stderr, "%s: %s: %s\n", program, path, ps.message());
    std::printf("wrote %s/trajectory.tum, frames.csv, report.json, report.svg\n", config.output.directory);
  }
  std::printf("%s\n", json);
  std::fflush(stdout);
  delete[] t;
  delete[] est;
  delete[] gt;
  delete[] degraded;
  for (double* l : lat) delete[] l;
  delete[] lat_scratch;
  if (figures != nullptr) *figures = f;
  return 0;
}

}  // namespace swba::app
