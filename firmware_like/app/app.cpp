#include "firmware_like/app/app.hpp"

#include <errno.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdarg>
#include <cstring>
#include <new>

#include "common/alloc_guard.hpp"
#include "drivers/linux/monotonic_clock.hpp"
#include "firmware_like/app/recorder.hpp"
#include "firmware_like/app/text.hpp"
#include "firmware_like/report/step_metrics.hpp"

namespace swba::app {
namespace {

std::int64_t WallNs() noexcept { return drivers::MonotonicClock().NowNs(); }
std::int64_t WallNsCtx(void*) { return WallNs(); }
std::int64_t FrontendNow() noexcept { return WallNs(); }

double Ms(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-6; }

// mkdir -p for the output folder (Init only).
Status MakeDirectories(const char* path) noexcept {
  char buf[sizeof(Path)];
  FormatTo(buf, sizeof(buf), "%s", path);
  const std::size_t n = std::strlen(buf);
  for (std::size_t i = 1; i <= n; ++i) {
    if (buf[i] == '/' || buf[i] == '\0') {
      const char keep = buf[i];
      buf[i] = '\0';
      if (mkdir(buf, 0755) != 0 && errno != EEXIST) {
        return Status(StatusCode::kIoError, "cannot create the output directory", "output.directory");
      }
      buf[i] = keep;
    }
  }
  return Status::Ok();
}

// stdio buffers in static memory: fopen allocates its FILE at Init, and with a buffer of
// our own no later write allocates.
char g_tum_buffer[1 << 16];
char g_csv_buffer[1 << 16];

}  // namespace

const char* FrameQualityName(FrameQuality q) noexcept {
  switch (q) {
    case FrameQuality::kGood: return "good";
    case FrameQuality::kDegraded: return "degraded";
    case FrameQuality::kInitial: return "initial";
  }
  return "?";
}

const char* RunEndName(RunEnd e) noexcept {
  switch (e) {
    case RunEnd::kMaxFrames: return "max_frames";
    case RunEnd::kEndOfData: return "end_of_data";
    case RunEnd::kStopRequested: return "stop_requested";
  }
  return "?";
}

App::~App() {
  (void)Shutdown();
  correction_.Reset();  // stops and joins the thread first
  delete[] entries_;
  delete[] records_;
  delete[] arena_memory_;
}

void App::Log(const char* fmt, ...) noexcept {
  if (config_.output.quiet || log_ == nullptr) return;
  va_list args;
  va_start(args, fmt);
  std::vfprintf(log_, fmt, args);
  va_end(args);
  std::fputc('\n', log_);
  std::fflush(log_);
}

Status App::Init(const AppConfig& config, ConfigError* error) noexcept {
  if (initialised_) return Status(StatusCode::kFailedPrecondition, "Init called twice");
  config_ = config;
  log_ = config_.output.trajectory_to_stdout ? stderr : stdout;
  auto fail = [&](const Status& s, const char* what) {
    if (error != nullptr && error->text[0] == '\0') {
      FormatTo(error->text, sizeof(error->text), "%s: %s%s%s", what, s.key() ? s.key() : "", s.key() ? ": " : "",
                    s.message());
    }
    return s;
  };
  if (config_.loop.mlockall) {
    memory_locked_ = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    if (!memory_locked_) Log("swba_fw: mlockall not permitted (%s): running with pageable memory", std::strerror(errno));
  }
  if (config_.loop.realtime_priority > 0) {
    sched_param p{};
    p.sched_priority = config_.loop.realtime_priority;
    realtime_scheduling_ = sched_setscheduler(0, SCHED_FIFO, &p) == 0;
    if (!realtime_scheduling_) {
      Log("swba_fw: SCHED_FIFO %d not permitted (%s): running at normal priority", config_.loop.realtime_priority,
          std::strerror(errno));
    }
  }
  {
    ConfigTree* scratch = new (std::nothrow) ConfigTree;
    if (scratch == nullptr) return fail(Status(StatusCode::kCapacityExceeded, "out of memory"), "init");
    const Status s = ResolveCalibration(&config_, scratch, error);
    delete scratch;
    if (!s.ok()) return fail(s, "calibration");
  }
  board_ = BoardFor(config_.board);
  if (board_ == nullptr) return fail(Status(StatusCode::kInvalidArgument, "unknown board", "board"), "board");
  Status s = board_->Init(config_);
  if (!s.ok()) return fail(s, BoardName(config_.board));

  frontend::FrontendConfig fc = config_.frontend;
  fc.now_ns = FrontendNow;
  s = fe_.Emplace().Init(board_->calibration(), fc);
  if (!s.ok()) return fail(s, "front-end");
  const Mat3 R = fe_->rectification().R_rect_left;
  T_rect_raw_ = SE3(SO3::FromMatrix(R), Vec3::Zero());

  arena_bytes_ = SlidingWindowEstimator::ArenaBytes();
  arena_memory_ = new (std::nothrow) unsigned char[arena_bytes_];
  if (arena_memory_ == nullptr) return fail(Status(StatusCode::kCapacityExceeded, "cannot allocate the estimator arena"), "estimator");
  arena_.Emplace(arena_memory_, arena_bytes_);
  if (config_.mavlink.enabled) config_.window.pose_covariance = true;  // the message carries it
  s = est_.Emplace().Init(config_.window, fe_->model(), arena_.get());
  if (!s.ok()) return fail(s, "estimator");
  s = mavlink_.Open(config_.mavlink, T_rect_raw_.Inverse());
  if (!s.ok()) return fail(s, "mavlink");
  obs_.Emplace();

  record_capacity_ = config_.output.record_capacity;
  if (record_capacity_ > 0) {
    records_ = new (std::nothrow) FrameRecord[record_capacity_];
    if (records_ == nullptr) return fail(Status(StatusCode::kCapacityExceeded, "cannot allocate the frame records", "output.record_capacity"), "output");
  }
  s = MakeDirectories(config_.output.directory);
  if (!s.ok()) return fail(s, config_.output.directory);
  char path[sizeof(Path) + 32];
  FormatTo(path, sizeof(path), "%s/trajectory.tum", config_.output.directory);
  tum_ = std::fopen(path, "w");
  FormatTo(path, sizeof(path), "%s/frames.csv", config_.output.directory);
  frames_csv_ = std::fopen(path, "w");
  if (tum_ == nullptr || frames_csv_ == nullptr) {
    return fail(Status(StatusCode::kIoError, "cannot open the output files", "output.directory"), config_.output.directory);
  }
  std::setvbuf(tum_, g_tum_buffer, _IOFBF, sizeof(g_tum_buffer));
  std::setvbuf(frames_csv_, g_csv_buffer, _IOFBF, sizeof(g_csv_buffer));
  std::fprintf(tum_, "# swba trajectory: t tx ty tz qx qy qz qw (left camera to world; TUM/evo format)\n");
  std::fprintf(frames_csv_,
               "t_s,quality,keyframe,tracked,observations,frontend_ms,estimator_ms,total_ms,age_ms,"
               "step_ratio,step_rot_err_deg\n");
  s = InitCorrection();
  if (!s.ok()) return fail(s, "loop_closure");
  // The first output on the log stream allocates its buffer: do it here.
  Log("swba_fw: %s; mode %s; budget %.1f ms; window %u keyframes, %u landmarks; arena %zu bytes", board_->description(),
      config_.window.mode == WindowMode::kFixed ? "fixed" : "marginalize", config_.BudgetMs(),
      config_.window.max_keyframes, config_.window.max_landmarks, arena_bytes_);
  std::fflush(stdout);
  std::fflush(stderr);
  initialised_ = true;
  return Status::Ok();
}

Status App::Arm() noexcept {
  if (!initialised_) return Status(StatusCode::kFailedPrecondition, "Arm before Init");
  if (armed_) return Status::Ok();
  const Status s = board_->Start();
  if (!s.ok()) return s;
  started_ = true;
  allocs_at_arm_ = alloc_guard::AllocationCount();
  violations_at_arm_ = alloc_guard::ViolationCount();
  alloc_guard::Forbid();
  armed_ = true;
  wall_start_ns_ = WallNs();
  return Status::Ok();
}

std::uint64_t App::allocations_after_init() const noexcept {
  if (shut_down_) return allocs_at_stop_ - allocs_at_arm_;
  return armed_ ? alloc_guard::AllocationCount() - allocs_at_arm_ : 0;
}
std::uint64_t App::violations_after_init() const noexcept {
  if (shut_down_) return violations_at_stop_ - violations_at_arm_;
  return armed_ ? alloc_guard::ViolationCount() - violations_at_arm_ : 0;
}

RunEnd App::Run(const volatile std::sig_atomic_t* stop_flag) noexcept {
  if (!armed_) return RunEnd::kStopRequested;
  hal::StereoCamera& cam = board_->camera();
  const std::int64_t timeout_ns = static_cast<std::int64_t>(config_.loop.wait_timeout_ms * 1e6);
  for (;;) {
    // Every turn: after a pair, a timeout or an error (each at most loop.wait_timeout_ms).
    if (watchdog_ != nullptr) watchdog_->Tick(WallNs());
    if (stop_flag != nullptr && *stop_flag != 0) return RunEnd::kStopRequested;
    if (config_.loop.max_frames > 0 && health_.frames >= config_.loop.max_frames) return RunEnd::kMaxFrames;
    hal::StereoFrame f;
    const Status st = cam.WaitPair(timeout_ns, &f);
    board_->PaceFrame();
    if (!st.ok()) {
      if (st.code() == StatusCode::kOutOfRange) return RunEnd::kEndOfData;  // a recording ended
      if (st.code() == StatusCode::kTimeout) ++health_.timeouts;
      else if (st.code() == StatusCode::kDeviceLost) ++health_.device_lost;
      else ++health_.camera_errors;
      if (++error_run_ == 1 || error_run_ % 100 == 0) {
        Log("camera: %s (%u in a row); the loop goes on", st.message(), error_run_);
      }
      if (error_run_ >= config_.loop.max_consecutive_errors && st.code() != StatusCode::kDeviceLost) {
        // Something is stuck (no pulses, a wedged stream): restart the cameras once per burst.
        (void)board_->Stop();
        (void)board_->Start();
        ++health_.camera_restarts;
        error_run_ = 0;
        Log("camera: restarted after %u errors in a row", config_.loop.max_consecutive_errors);
      }
      continue;
    }
    error_run_ = 0;
    ProcessPair(f, false);
  }
}

void App::ProcessPair(const hal::StereoFrame& f, bool draining) noexcept {
  ++health_.pairs;
  const std::int64_t t0 = WallNs();
  if (recorder_ != nullptr) recorder_->Offer(f);  // a copy into a slot; late frames too
  const std::int64_t budget_ns = static_cast<std::int64_t>(config_.BudgetMs() * 1e6);
  const std::int64_t stamp = f.left_meta.timestamp_ns;
  const std::int64_t age_ns = board_->clock().NowNs() - stamp;
  if (config_.loop.drop_late_frames && !draining && age_ns > budget_ns) {
    // We are behind: processing this frame would only add latency. Drop it.
    (void)board_->camera().Release(f);
    ++health_.dropped_late;
    return;
  }
  FrameRecord r;
  r.t_ns = stamp;
  SE3 truth;
  r.has_truth = board_->GroundTruth(f, &truth);  // while the frame is held
  if (r.has_truth) r.T_wc_truth = truth;
  FrameObservations& obs = *obs_.get();
  const Status fs = fe_->ProcessFrame(f.left, f.right, stamp, &obs);
  // kDataLoss: an uninformative image, recognised before tracking; the front-end kept its
  // tracks and the estimator only predicts (below).
  const bool uninformative = fs.code() == StatusCode::kDataLoss;
  if (!fs.ok() && !uninformative) ++health_.frontend_errors;
  (void)board_->camera().Release(f);  // the images are no longer needed
  obs.frame_index = frame_index_++;
  if (obs_hook_ != nullptr) obs_hook_(obs_hook_ctx_, &obs);
  r.observations = static_cast<std::uint32_t>(obs.observations.size());
  if (first_frame_) {
    // The first pose: the ground truth when the board has it (sim, datasets), else the origin.
    est_->Reset(r.has_truth ? truth * T_rect_raw_.Inverse() : SE3());
    first_frame_ = false;
  }
  HandOverPending(obs.frame_index);  // between frames: the keyframe the last one made leave next
  ApplyCorrection(obs.frame_index);  // ... and the window moves before this one
  const std::int64_t t1 = WallNs();
  const std::int64_t deadline = t0 + budget_ns - static_cast<std::int64_t>(config_.loop.solver_reserve_ms * 1e6);
  const FrameResult res = uninformative                ? est_->SkipFrame(stamp)
                          : config_.loop.deterministic ? est_->ProcessFrame(obs)
                                                       : est_->ProcessFrame(obs, WallNsCtx, nullptr, deadline);
  r.T_wc_map = res.T_wc * T_rect_raw_;
  r.T_wc = T_pub_world_ * r.T_wc_map;  // continuous across corrections (app_correction.cpp)
  r.correction_applied = correction_applied_;
  correction_applied_ = false;
  r.keyframe = res.keyframe;
  r.tracked = res.tracked;
  r.motion_chi2 = static_cast<float>(res.motion_chi2);
  r.quality = res.quality == PoseQuality::kGood       ? FrameQuality::kGood
              : res.quality == PoseQuality::kDegraded ? FrameQuality::kDegraded
                                                      : FrameQuality::kInitial;
  const std::int64_t t2 = WallNs();
  r.frontend_ms = static_cast<float>(Ms(t1 - t0));
  r.estimator_ms = static_cast<float>(Ms(t2 - t1));
  r.age_ms = static_cast<float>(Ms(age_ns));

  const std::uint64_t reinits = health_.reinitialisations;
  TrackRecovery(uninformative, fs, res, r);
  OfferKeyframe(res, obs, reinits != health_.reinitialisations);
  Publish(r);
  mavlink_.Publish(stamp, r.T_wc, res, health_.reinitialisations);
  const std::int64_t t3 = WallNs();
  r.total_ms = static_cast<float>(Ms(t3 - t0));
  if (t3 - t0 > budget_ns) ++health_.deadline_misses;
  if (draining) ++health_.drained;
  ++health_.frames;
  health_.frontend_ms_max = std::max(health_.frontend_ms_max, static_cast<double>(r.frontend_ms));
  health_.estimator_ms_max = std::max(health_.estimator_ms_max, static_cast<double>(r.estimator_ms));
  health_.total_ms_max = std::max(health_.total_ms_max, static_cast<double>(r.total_ms));
  if (r.has_truth) {
    if (have_last_truth_) path_m_ += (truth.translation() - last_truth_position_).norm();
    last_truth_position_ = truth.translation();
    have_last_truth_ = true;
  }
  WriteCsvRow(r);
  if (record_count_ < record_capacity_) records_[record_count_++] = r;
  else ++health_.records_full;
  // Deterministic runs keep virtual time independent of how fast this machine is.
  if (board_->virtual_time() && config_.loop.charge_processing_time && !config_.loop.deterministic) {
    board_->ChargeProcessing(t3 - t0);
  }

  LogPeriodic(stamp, t3, r, truth);
  if (hook_ != nullptr) hook_(hook_ctx_, *this, r);
}

void App::TrackRecovery(bool uninformative, const Status& fs, const FrameResult& res,
                        const FrameRecord& r) noexcept {
  // Recovery. A loss episode starts at the first degraded frame and ends at the first good
  // one; while it lasts the map is re-initialised after reinit_after_degraded degraded
  // frames, then after twice, four times ... as many (at most 16x): a long blind stretch
  // (covered lens, a textureless wall) does not thrash the map or the log.
  if (uninformative) {
    // Not a tracking loss (re-initialising could not help: there is nothing to initialise
    // from); it neither starts nor ends a loss episode. Logged at the first and every 100th.
    ++health_.degraded;
    if (health_.uninformative++ % 100 == 0) {
      Log("frame %llu: uninformative image (%s): motion-prior pose published, tracks kept (%llu so far)",
          static_cast<unsigned long long>(health_.frames), fs.message(),
          static_cast<unsigned long long>(health_.uninformative));
    }
  } else if (r.quality == FrameQuality::kDegraded) {
    ++health_.degraded;
    ++degraded_run_;
    if (episode_frames_++ == 0) {
      Log("frame %llu: tracking degraded (%u inliers of %u observations): publishing motion-model poses",
          static_cast<unsigned long long>(health_.frames), r.tracked, r.observations);
    }
    const std::uint32_t wait = config_.loop.reinit_after_degraded << std::min<std::uint32_t>(episode_reinits_, 4);
    if (degraded_run_ >= wait) {
      est_->Reset(res.T_wc);
      fe_->Reset();
      ++health_.reinitialisations;
      ++episode_reinits_;
      Log("frame %llu: tracking lost for %u frames: map re-initialised at the last pose (attempt %u)",
          static_cast<unsigned long long>(health_.frames), degraded_run_, episode_reinits_);
      degraded_run_ = 0;
    }
  } else if (r.quality == FrameQuality::kGood) {
    if (episode_frames_ > 0) {
      Log("frame %llu: tracking recovered after %u degraded frames (%u re-initialisations)",
          static_cast<unsigned long long>(health_.frames), episode_frames_, episode_reinits_);
    }
    degraded_run_ = episode_frames_ = episode_reinits_ = 0;
  }
}

void App::LogPeriodic(std::int64_t stamp, std::int64_t t3, const FrameRecord& r, const SE3& truth) noexcept {
  // Health and progress lines, paced by stream time.
  if (first_stamp_ns_ < 0) {
    first_stamp_ns_ = stamp;
    next_health_ns_ = stamp + static_cast<std::int64_t>(config_.loop.health_period_s * 1e9);
    next_progress_ns_ = stamp + static_cast<std::int64_t>(config_.loop.progress_period_s * 1e9);
  }
  if (config_.loop.progress_period_s > 0.0 && stamp >= next_progress_ns_) {
    next_progress_ns_ += static_cast<std::int64_t>(config_.loop.progress_period_s * 1e9);
    const double el = static_cast<double>(t3 - wall_start_ns_) * 1e-9;
    if (r.has_truth) {
      const double err = (r.T_wc.translation() - truth.translation()).norm();
      Log("progress: frame %llu  %.1f fps  keyframes %llu  position error %.3f m over %.1f m (%.2f%%)",
          static_cast<unsigned long long>(health_.frames), el > 0 ? static_cast<double>(health_.frames) / el : 0.0,
          static_cast<unsigned long long>(est_->health().keyframes), err, path_m_,
          path_m_ > 0 ? 100.0 * err / path_m_ : 0.0);
    } else {
      Log("progress: frame %llu  %.1f fps  keyframes %llu", static_cast<unsigned long long>(health_.frames),
          el > 0 ? static_cast<double>(health_.frames) / el : 0.0,
          static_cast<unsigned long long>(est_->health().keyframes));
    }
  }
  if (config_.loop.health_period_s > 0.0 && stamp >= next_health_ns_) {
    next_health_ns_ += static_cast<std::int64_t>(config_.loop.health_period_s * 1e9);
    char line[1536];
    FormatHealth(line, sizeof(line));
    Log("%s", line);
  }
}

void App::WriteCsvRow(const FrameRecord& r) noexcept {
  std::fprintf(frames_csv_, "%lld.%09lld,%s,%d,%u,%u,%.3f,%.3f,%.3f,%.3f,", static_cast<long long>(r.t_ns / 1000000000LL),
               static_cast<long long>(r.t_ns % 1000000000LL), FrameQualityName(r.quality), r.keyframe ? 1 : 0, r.tracked,
               r.observations, static_cast<double>(r.frontend_ms), static_cast<double>(r.estimator_ms),
               static_cast<double>(r.total_ms), static_cast<double>(r.age_ms));
  // The step from the previous frame against ground truth (report::ComputeStepError, as the
  // run report summarises it); empty fields where it is not measured.
  report::StepError step;
  const bool has_step = r.has_truth && have_last_row_ && last_row_.has_truth;
  if (has_step) step = report::ComputeStepError(last_row_.T_wc, r.T_wc, last_row_.T_wc_truth, r.T_wc_truth,
                                        report::StepConfig{});
  if (has_step && step.has_ratio) std::fprintf(frames_csv_, "%.6f", step.trans_ratio);
  std::fputc(',', frames_csv_);
  if (has_step && std::isfinite(step.rot_err_deg)) std::fprintf(frames_csv_, "%.6f", step.rot_err_deg);
  std::fputc('\n', frames_csv_);
  last_row_ = r;
  have_last_row_ = true;
}

void App::Publish(const FrameRecord& r) noexcept {
  const Quat& q = r.T_wc.rotation().quaternion();
  const Vec3& t = r.T_wc.translation();
  char line[192];
  if (!FormatTo(line, sizeof(line), "%lld.%09lld %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n",
                              static_cast<long long>(r.t_ns / 1000000000LL), static_cast<long long>(r.t_ns % 1000000000LL),
                t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w())) {
    return;
  }
  std::fputs(line, tum_);
  // On disk at every keyframe (a crash or a power cut loses at most the frames since the
  // last one), and at Shutdown. The buffer is ours: fflush does not allocate.
  if (r.keyframe) std::fflush(tum_);
  if (config_.output.trajectory_to_stdout) std::fputs(line, stdout);
}

void App::FormatHealth(char* out, std::size_t n) const noexcept {
  // glibc's printf takes a heap scratch buffer for formats with more than about 16
  // conversions (printf_positional): the line is written in pieces of fewer.
  const WindowHealth& w = est_->health();
  const hal::CameraStats cs = board_->camera().Stats();
  using U = unsigned long long;
  std::size_t used = 0;
  auto put = [&](bool) {
    used = std::strlen(out);
  };
  out[0] = '\0';
  put(FormatTo(out, n, "health: frames=%llu keyframes=%llu landmarks=%u degraded=%llu reinit=%llu dropped_late=%llu ",
               static_cast<U>(health_.frames), static_cast<U>(w.keyframes), est_->num_landmarks(),
               static_cast<U>(health_.degraded), static_cast<U>(health_.reinitialisations),
               static_cast<U>(health_.dropped_late)));
  put(FormatTo(out + used, n - used, "deadline_misses=%llu fe_ms_max=%.2f est_ms_max=%.2f total_ms_max=%.2f ",
               static_cast<U>(health_.deadline_misses), health_.frontend_ms_max, health_.estimator_ms_max,
               health_.total_ms_max));
  put(FormatTo(out + used, n - used, "sync_pairs=%llu sync_drop_l=%llu sync_drop_r=%llu timeouts=%llu device_lost=%llu ",
               static_cast<U>(cs.sync.pairs), static_cast<U>(cs.sync.dropped_left),
               static_cast<U>(cs.sync.dropped_right), static_cast<U>(health_.timeouts),
               static_cast<U>(health_.device_lost)));
  put(FormatTo(out + used, n - used, "fe_errors=%llu uninformative_frames=%llu outliers=%llu evicted=%llu ",
               static_cast<U>(health_.frontend_errors), static_cast<U>(health_.uninformative),
               static_cast<U>(w.outliers_removed + w.tracking_outliers), static_cast<U>(w.landmarks_evicted)));
  put(FormatTo(out + used, n - used, "solver_deadline=%llu heap_after_init=%llu ",
               static_cast<U>(w.solver_deadline), static_cast<U>(allocations_after_init())));
  // The devices: SCHED_FIFO of the loop and of the trigger thread, the trigger line, the
  // frames each side could not match, the capture driver's refusals.
  const DeviceCounters d = board_->device_counters();
  put(FormatTo(out + used, n - used,
               "loop_rt=%d trig_rt=%d trig_pulses=%llu trig_overrun=%llu trig_late=%llu trig_line_err=%llu ",
               realtime_scheduling_ ? 1 : 0, d.has_trigger && d.trigger.realtime_scheduling ? 1 : 0,
               static_cast<U>(d.trigger.pulses_issued), static_cast<U>(d.trigger.records_overrun),
               static_cast<U>(d.trigger.deadlines_missed), static_cast<U>(d.trigger.line_errors)));
  put(FormatTo(out + used, n - used,
               "unmatched_l=%llu unmatched_r=%llu err_buf=%llu nonmono=%llu conv_err=%llu stream_restarts=%llu",
               static_cast<U>(cs.sync.left.unmatched), static_cast<U>(cs.sync.right.unmatched),
               static_cast<U>(d.error_buffers), static_cast<U>(d.non_monotonic_stamps),
               static_cast<U>(d.conversion_errors), static_cast<U>(d.stream_restarts)));
  if (config_.mavlink.enabled) {
    const MavlinkHealth& m = mavlink_.health();
    put(FormatTo(out + used, n - used, " mav_sent=%llu mav_dropped=%llu mav_errors=%llu mav_no_cov=%llu",
                 static_cast<U>(m.sent), static_cast<U>(m.dropped), static_cast<U>(m.errors),
                 static_cast<U>(m.no_covariance)));
  }
  if (correction_ && used + 1 < n) {
    out[used++] = ' ';
    FormatCorrectionHealth(out + used, n - used);
    used = std::strlen(out);
  }
  if (recorder_ != nullptr && used + 1 < n) {
    out[used++] = ' ';
    recorder_->FormatHealth(out + used, n - used);
  }
}

Status App::Shutdown() noexcept {
  if (!initialised_ || shut_down_) return Status::Ok();
  Status result;
  if (started_) {
    // Stop the trigger, then process what was already exposed (bounded by the driver's
    // buffers), then stop the cameras.
    board_->StopTrigger();
    const int max_drain = 16;
    for (int i = 0; i < max_drain; ++i) {
      hal::StereoFrame f;
      const Status st = board_->camera().WaitPair(20000000, &f);
      if (!st.ok()) break;
      ProcessPair(f, true);
    }
    result = board_->Stop();
  }
  FinishCorrection();  // still without heap: the last keyframes and the final solve
  if (armed_) {
    allocs_at_stop_ = alloc_guard::AllocationCount();
    violations_at_stop_ = alloc_guard::ViolationCount();
    alloc_guard::Allow();
  }
  armed_ = false;
  shut_down_ = true;
  if (tum_ != nullptr) std::fclose(tum_);
  if (frames_csv_ != nullptr) std::fclose(frames_csv_);
  tum_ = frames_csv_ = nullptr;
  mavlink_.Close();
  WriteCorrectedKeyframes();
  return result;
}

}  // namespace swba::app
