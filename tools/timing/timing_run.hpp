// swba_timing's engine: drives every stage at its worst case, measures it, computes the
// operation-count bound from the capacities and projects both onto a target CPU.
// Host tool: std::vector, std::string allowed (never linked by the product).
#pragma once

#include <string>
#include <vector>

namespace swba::timing {

// A CPU the budget is checked on (config/targets/*.txt, `key value` lines).
struct Target {
  std::string name = "host";
  double clock_hz = 0.0;        // 0: unknown
  double flops_per_s = 0.0;     // sustained f64 FLOP/s on small dense blocks; 0: measure
  double pixel_ops_per_s = 0.0; // sustained scalar 8-bit/int/f32 ops/s; 0: measure
  std::string source;           // the file it came from
};
// Parses a target file; false with `error` set on a malformed line or missing key.
bool LoadTarget(const std::string& path, Target* target, std::string* error);

struct RunOptions {
  bool quick = false;           // a few frames per stage: correctness, not timing
  double budget_ms = 50.0;      // per frame (50 ms at 20 Hz)
  double rate_hz = 20.0;
  Target target;                // measured rates are filled in for "host"
  int frontend_frames = 2000;
  int tracking_solves = 4000;
  int ba_solves = 600;
  int marginalizations = 4000;
  int window_frames = 1200;
  bool emulated = false;        // under qemu: timings meaningless, verdict not given
  bool verbose = true;
  bool wall_clock = false;      // steady_clock instead of thread CPU time per sample
};

struct StageResult {
  std::string name;
  std::string unit;             // "flop" (f64) or "pixop" (scalar pixel ops)
  std::vector<double> ms;       // every measured sample [ms]
  double p50_ms = 0, p999_ms = 0, max_ms = 0;
  double bound_ops = 0;         // operation count at the capacities
  double bound_ms = 0;          // bound_ops / this machine's rate
  double case_ops_max = -1;     // largest op count of a measured case (-1: not observable)
  double target_ms = 0;         // projected onto the target: max(bound, scaled measured)
  bool bound_holds() const { return bound_ms >= max_ms; }
  double ratio() const { return max_ms > 0 ? bound_ms / max_ms : 0.0; }
};

struct Report {
  double host_flops_per_s = 0;      // measured at start-up
  double host_pixel_ops_per_s = 0;
  Target target;
  double budget_ms = 0, rate_hz = 0;
  std::string clock;                // what the samples measure
  std::vector<StageResult> stages;  // front-end sub-stages, then the estimator stages
  double frame_measured_max_ms = 0; // front-end total + estimator keyframe, worst of each
  double frame_bound_ms = 0;        // sum of the bounds of the same stages
  double frame_target_ms = 0;       // projected onto the target
  double margin_ms = 0;             // budget - frame_target_ms
  bool pass = false;
  bool emulated = false;
  std::vector<std::string> notes;   // what did not hold, and by how much
  std::string json;                 // one line, the figures
};

Report Run(const RunOptions& options);
// The table (stdout of the tool, without the JSON line).
std::string FormatReport(const Report& r);

}  // namespace swba::timing
