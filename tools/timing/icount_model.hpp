// swba_timing's second projection: instruction counts x cycles per instruction
// (docs/timing_budget.md "Instruction-count projection").
//
// The rate model (timing_run.cpp ProjectOnto) scales the host's measured cost per unit by
// a guessed host/target rate ratio. This one rests on counts instead:
//   - the dynamic aarch64 instructions per work unit of every calibration kernel, counted
//     under qemu-aarch64 at two unit counts (swba_icount, icount_count.py,
//     icount_regen.sh; the data file config/icount/aarch64_kernels.txt), the slope
//     between the two giving the count per unit without the fixed part;
//   - per target a clock, an IPC per kernel class with a low / central / high value and
//     the sustained memory bandwidth (config/icount/<target>.txt, from published figures);
//   - the same bound formulas as the rate model (timing_run.cpp SetFrontendBounds /
//     SetEstimatorBounds: work at the capacities x cost per unit), fed with
//     ns/unit = max(instructions/unit / (IPC f), bytes/unit / bandwidth).
// The low / high IPC (and bandwidth) give the method's error bar on every stage.
// Host tool code: std::vector, std::string allowed.
#pragma once

#include <string>
#include <vector>

#include "firmware_like/timing/worst_case.hpp"
#include "timing_run.hpp"

namespace swba::timing {

// One kernel's counts at two amounts of work (instructions of its timed regions).
struct KernelCount {
  std::string name, unit;
  double units1 = 0, insn1 = 0, units2 = 0, insn2 = 0;
  // Instructions per unit: the slope between the two points (the fixed part excluded).
  double PerUnit() const { return units2 > units1 ? (insn2 - insn1) / (units2 - units1) : 0.0; }
  // The fixed part the slope excludes [instructions] (intercept at 0 units).
  double Fixed() const { return insn1 - PerUnit() * units1; }
};

struct IcountData {
  std::string commit, date, host, compiler, qemu, source;
  std::vector<KernelCount> kernels;
  const KernelCount* Find(const std::string& name) const;
};
// Parses config/icount/aarch64_kernels.txt; false with `error` on a malformed line.
bool LoadIcountData(const std::string& path, IcountData* data, std::string* error);

// The check of the counts: every kernel in `names` present once, both points positive,
// the second with more units, the slope positive and the fixed part at most 5% of the
// larger count (a kernel whose count does not grow with its units in proportion measures
// something else than its unit). Returns one message per failure; empty: valid.
std::vector<std::string> CheckIcountData(const IcountData& data, const std::vector<std::string>& names);

// A target's CPU for this model: low / central / high.
struct Range {
  double low = 0, mid = 0, high = 0;
};
struct CpuModel {
  std::string name, source;
  double clock_hz = 0;
  Range ipc_int;             // scalar 8-bit / int / f32 image code (the "int" kernels)
  Range ipc_f64;             // f64 small dense blocks (Eigen fixed-size, the "f64" kernels)
  Range ipc_mem;             // the streaming image pass (pyramid) while it computes
  Range stream_bytes_per_s;  // sustained DRAM bandwidth, bytes read + written (STREAM copy)
};
bool LoadCpuModel(const std::string& path, CpuModel* cpu, std::string* error);

// Which class (and so which IPC) a kernel runs at: the rate model's kind of its stage.
const char* KernelClass(const std::string& kernel);
// Bytes moved per unit of the memory-bound kernels (0 for the others), from the data layouts.
double KernelBytesPerUnit(const std::string& kernel);

// The instruction-count model's cost per unit of one kernel on one CPU [ns]; `level` 0 the
// fast end (high IPC, high bandwidth), 1 central, 2 the slow end.
double IcountNsPerUnit(const KernelCount& k, const CpuModel& cpu, int level);

struct IcountStage {
  std::string name;
  double rate_ms = 0;          // the rate model on this target (ProjectOnto's rule)
  double ms[3] = {0, 0, 0};    // the instruction-count model: fast, central, slow end
};
struct IcountProjection {
  std::string target;
  std::vector<IcountStage> stages;  // the report's stages, in its order
  double rate_frame_ms = 0;         // ProjectOnto(r, target).frame_ms
  double frame_ms[3] = {0, 0, 0};   // fe_total + estimator_keyframe
  std::vector<std::string> missing; // report kernels without a count
};
// Both projections of a finished run onto one target.
IcountProjection ProjectIcount(const Report& r, const Target& rate_target, const IcountData& data,
                               const CpuModel& cpu);

// The side-by-side table swba_timing prints (rate model | instruction-count model) for the
// targets of config/icount/ found beside config/targets/ under `source_dir`, and the
// per-kernel disagreement. Never fails: a missing file is said in the text.
std::string FormatIcountComparison(const Report& r, const std::string& source_dir);

namespace internal {
struct FrontendSeries;
struct CalibrationKernels;
// timing_run.cpp's bound formulas, with the per-unit costs (KernelResult::upper) given.
void ApplyFrontendBounds(const UnitCosts& u, FrontendSeries* fs);
void ApplyEstimatorBounds(const UnitCosts& u, StageResult* tracking, StageResult* ba, StageResult* marg,
                          StageResult* kf);
}  // namespace internal

}  // namespace swba::timing
