// The worst-case frame model: the work of one frame at a configuration's capacities and
// work caps (op_model.hpp) times the cost of one unit of each kernel, per stage.
//
// One model for every user: swba_timing computes its bound on the host with the costs it
// measured and projects it onto a target with the costs scaled by the target's reference
// rates; `swba_timing --fit` searches the capacities against it; swba_fw refuses at Init a
// config that names a target (timing.target) whose worst case does not fit its budget
// (docs/timing_budget.md). Pure arithmetic: no allocation, no clock, no I/O.
#pragma once

namespace swba::timing {

// The shape of the worst-case frame: what the configuration allows one frame to do.
struct WorkShape {
  double width = 752, height = 480;  // image size [px]
  int pyramid_levels = 4;            // FrontendConfig::pyramid_levels (= LK levels)
  int lk_iterations = 10;            // LkParams::max_iterations, per level
  int grid_cell_px = 32;             // detection grid
  int features = 300;                // FrontendConfig::max_tracks (<= kMaxFeatures)
  int keyframes = 10;                // WindowConfig::max_keyframes
  int landmarks = 1024;              // WindowConfig::max_landmarks
  int max_disparity_px = 96;         // full stereo search range
  int rescue_max_shift_px = 96;      // the rescue's global-shift range at level 0
  bool relocalisation = true;
  bool map_tracking = true;          // FrontendConfig::map_capacity > 0
  int solver_iterations = 10;        // the window solve's iteration cap
  int tracking_iterations = 10;      // TrackPose's LM iterations
  // The front-end's per-frame work caps; 0: uncapped (the capacities alone).
  double lk_cap = 40000, detect_cells_cap = 4096, zncc_cap = 65536, ransac_cap = 192;
};

// The cost of one unit of each calibration kernel's loop on one machine [ns per unit]
// (tools/timing/kernels.hpp names the kernels). lk_call is one full-depth LK call of the
// reference kernel (kLkReferenceUnits LK iteration units: 4 levels x (1 + 10)); reloc is
// one relocalisation's descriptors and their matching (k_brief).
struct UnitCosts {
  double remap_px = 0, pyramid_px = 0, fast_px = 0, lk_call = 0, shift_sample = 0, zncc_match = 0,
         ransac_flop = 0, reloc = 0, bookkeeping_flop = 0, tracking_flop = 0, ba_flop = 0, marg_flop = 0;
};
constexpr double kLkReferenceUnits = 44.0;

// Which reference rate of a target projects a kernel's cost (config/targets/*.txt): the
// byte-bound kernel (the pyramid) with mem_bytes_per_s, the integer / f32 pixel kernels
// (the remap among them: its compact map leaves it instruction-bound) with
// pixel_ops_per_s, the f64 kernels with flops_per_s.
enum class CostKind { kMem, kInt, kF64 };
struct Rates {
  double flops_per_s = 0, pixel_ops_per_s = 0, mem_bytes_per_s = 0;
};
// `host` scaled by host rate / target rate of each kernel's kind.
UnitCosts ProjectCosts(const UnitCosts& host, const Rates& host_rates, const Rates& target_rates);

// The second core's load: a lower-priority thread on the other core takes no CPU time from
// the loop's core but shares the DRAM. The loop's memory-bound stage (the pyramid)
// gets the bandwidth it leaves: their time x 1 / (1 - share), share = the fraction of the
// DRAM bandwidth the other core uses, in [0, kMaxDramShare] (docs/timing_budget.md).
constexpr double kMaxDramShare = 0.9;
double MemSlowdown(double dram_share);

// Per-stage worst case [ms] on the machine the costs are of, and the terms of fe_track.
struct StageBounds {
  double rectify = 0, pyramid = 0, track = 0, detect = 0, match = 0, reject = 0, fe_total = 0;
  double tracking = 0, window_ba = 0, marginalization = 0, bookkeeping = 0, keyframe = 0, frame = 0;
  double lk = 0, shift = 0, reloc = 0, motion = 0, zncc = 0;  // fe_track's terms (zncc also fe_match)
  double map_search = 0;                                       // fe_detect's map-tracking term
  // The work counted (for the report): LK iteration units, full-depth reference calls, FAST
  // pixels, full-range matches, RANSAC FLOPs, estimator FLOPs.
  double lk_units = 0, lk_calls = 0, shift_samples = 0, detect_px = 0, match_calls = 0, reject_flops = 0,
         motion_flops = 0, tracking_flops = 0, ba_flops = 0, marg_flops = 0, bookkeeping_flops = 0;
};
StageBounds WorstCase(const WorkShape& shape, const UnitCosts& costs, double mem_slowdown = 1.0);

// The rescue's global-shift search of StereoFrontend::TrackPrevious: radius, stride and the
// top level's size for `levels` pyramid levels of a width x height image.
void RescueSearch(int width, int height, int levels, int max_shift_px, int* r, int* stride, int* top_w,
                  int* top_h);

}  // namespace swba::timing
