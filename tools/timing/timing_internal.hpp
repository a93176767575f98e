// swba_timing's engine, the parts its two files share (timing_run.cpp: the run, the bounds
// and the report; timing_stages.cpp: the stage drivers): the clocks a sample is taken with,
// the calibration-kernel repetitions, and the stage drivers' interface.
// Host tool: std::vector, std::string allowed (never linked by the product).
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>
#include <string>
#include <sys/resource.h>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "kernels.hpp"
#include "op_model.hpp"
#include "timing_run.hpp"

namespace swba::timing::internal {

using Clock = std::chrono::steady_clock;

inline std::int64_t SteadyNs() noexcept {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}
// CPU time of this thread: excludes the time other processes hold the core. On a shared
// host the wall-clock maximum is the longest preemption, not the code (measured: a 0.07 ms
// pyramid stage with a 16 ms wall-clock max); on the board the core is the estimator's.
inline std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}
inline std::int64_t CpuNow() noexcept { return ThreadCpuNs(); }

// Context switches of this thread so far (voluntary + involuntary).
inline long Switches() noexcept {
  rusage ru{};
  getrusage(RUSAGE_THREAD, &ru);
  return ru.ru_nvcsw + ru.ru_nivcsw;
}

// Both clocks and the switch count at one instant.
struct Mark {
  std::int64_t cpu = 0, wall = 0;
  long sw = 0;
};
inline Mark MarkNow() noexcept { return Mark{ThreadCpuNs(), SteadyNs(), Switches()}; }
// Adds the interval [a, b] to a stage.
inline void AddSample(StageResult* s, const Mark& a, const Mark& b, int work_id) {
  s->Add(static_cast<double>(b.cpu - a.cpu) * 1e-6, static_cast<double>(b.wall - a.wall) * 1e-6, b.sw != a.sw, work_id);
}

// Runs a kernel repetition and records its cost per unit.
template <typename F>
void Rep(KernelResult* k, F&& f) {
  const KernelRep r = f();
  if (r.units > 0) k->ns_per_unit.push_back(r.ns / r.units);
}
inline void SummarizeKernel(KernelResult* k) {
  std::vector<double> v = k->ns_per_unit;
  k->reps = static_cast<int>(v.size());
  if (v.empty()) return;
  std::sort(v.begin(), v.end());
  k->median = v[v.size() / 2];
  k->upper = v[(v.size() * 3) / 4];
  k->worst = v.back();
}
// Median rate [units/s] of a reference kernel run `reps` times back to back.
template <typename F>
double MedianRate(int reps, F&& f) {
  std::vector<double> rates;
  for (int r = 0; r < reps; ++r) {
    const KernelRep k = f();
    if (k.ns > 0) rates.push_back(k.units / (k.ns * 1e-9));
  }
  std::sort(rates.begin(), rates.end());
  return rates.empty() ? 0.0 : rates[rates.size() / 2];
}

// The calibration kernels repeated between the estimator stages' samples: the f64
// reference at two repetition sizes, 20 factorizations (~ a tracking solve or a
// marginalization) and 300 (~ a window solve or a keyframe frame), and the estimator
// stages' own code on smaller shapes (FLOPs from op_model.hpp): the bound extrapolates the
// cost per FLOP to the capacities through the op model.
struct CalibrationKernels {
  KernelResult chol{"k_chol54x20", "flop", {}, 0, 0, 0};
  KernelResult chol_big{"k_chol54x300", "flop", {}, 0, 0, 0};
  KernelResult trk_cal{"k_track150", "flop", {}, 0, 0, 0};
  KernelResult ba_cal{"k_ba10x150", "flop", {}, 0, 0, 0};
  KernelResult marg_cal{"k_marg48", "flop", {}, 0, 0, 0};
};

// The front-end's stages and kernels as RunFrontend measures them.
struct FrontendSeries {
  StageResult rectify, pyramid, track, detect, match, reject, total;
  double tracked_max = 0, detected_max = 0, stereo_max = 0, output_max = 0;
  std::uint64_t rescue_runs = 0, rescue_recovered = 0, lk_diverged = 0, fb_rejected = 0;
  std::uint64_t relocalisation_runs = 0, lk_cap_frames = 0, lk_cap_retries = 0, lk_cap_dropped = 0,
                zncc_cap_frames = 0;
  double lk_iterations_max = 0, zncc_max = 0;  // the most of one frame
  double uncapped_bound_ms = 0;  // fe_total's bound at the capacities alone (no work caps)
  KernelResult remap, pyr, fast, lk, shift, zncc, ransac, brief;
};

// The front-end as the tool configures it (FrontendConfig defaults, lk.epsilon_px = 0, the
// tool's clock hook), its capacities for the bound, and the rescue's search (radius,
// stride, top-level size) by StereoFrontend::TrackPrevious' formulas.
frontend::FrontendConfig ToolFrontendConfig();
FrontendCapacity FrontendBoundCapacity(const frontend::FrontendConfig& cfg);  // with the work caps
FrontendCapacity FrontendUncappedCapacity(const frontend::FrontendConfig& cfg);
constexpr int kFrontendWidth = 752, kFrontendHeight = 480;  // the driver's image size
// Adds an instance's counters (and per-frame maxima) to the driver's (timing_frontend.cpp).
void AddFrontendTotals(const frontend::StereoFrontend& fe, FrontendSeries* fs);
// fe_total's bound at the capacities alone (no work caps) [ms on this machine].
double FrontendUncappedMs(const Report& r);
void RescueSearch(const frontend::FrontendConfig& cfg, int* r, int* stride, int* top_w, int* top_h);

// The stage drivers (timing_stages.cpp): each drives its stage at its worst case, returns
// its samples (Run sets bound_ops and the bound) and appends what it saw to `notes`; the
// kernels in `kc` are repeated between the samples.
void RunFrontend(const RunOptions& o, FrontendSeries* fs, std::vector<std::string>* notes);
StageResult RunTrackingStage(const RunOptions& o, CalibrationKernels* kc,
                             std::vector<std::string>* notes);
StageResult RunWindowBaStage(const RunOptions& o, CalibrationKernels* kc,
                             std::vector<std::string>* notes);
StageResult RunMarginalizationStage(const RunOptions& o, CalibrationKernels* kc);
StageResult RunKeyframeStage(const RunOptions& o, CalibrationKernels* kc,
                             std::vector<std::string>* notes);

}  // namespace swba::timing::internal
