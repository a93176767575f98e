// RunApplication: the whole program around App, shared by swba_fw and swba_replay.
//   signals (SIGINT/SIGTERM -> stop flag) -> Init -> Arm -> Run -> Shutdown -> report.
// The report runs after Shutdown (the heap is allowed again): the text summary on stdout,
// out/report.json and out/report.svg, and, as the last stdout line, the same JSON object.
#pragma once

#include <csignal>

#include "firmware_like/app/app.hpp"

namespace swba::app {

struct RunFigures {
  std::uint64_t frames = 0, keyframes = 0;
  double path_length_m = 0.0, ate_rmse_m = 0.0, rpe_trans_pct = 0.0, drift_pct = 0.0;
  // The KITTI benchmark's sub-sequence errors [%], [deg/100 m]; NaN without a 100 m segment.
  double t_err_pct = 0.0, r_err_deg_per_100m = 0.0;
  double frame_ms_p50 = 0.0, frame_ms_p99 = 0.0, frame_ms_max = 0.0;
  std::uint64_t deadline_misses = 0, allocs_after_init = 0;
  bool has_truth = false;
  // NaN when not measured: closure without estimated motion, steps without ground truth
  // (the ratio also without a true step of at least report::StepConfig::min_true_step_m).
  double closure_pct = 0.0;            // 100 |p_end - p_start| / estimated path [%]
  double step_ratio_mean = 0.0;        // |estimated step| / |true step|
  double step_ratio_median = 0.0;
  double step_rot_err_mean_deg = 0.0;  // [deg]
  RunEnd end = RunEnd::kStopRequested;
};

// Installs SIGINT/SIGTERM handlers that ask the loop to stop, runs, reports. Returns the
// process exit code: 0 after a clean run (also after a signal), 1 when Init/Arm failed.
int RunApplication(App* app, const AppConfig& config, const char* program, RunFigures* figures = nullptr) noexcept;

}  // namespace swba::app
