// Calibration kernels of swba_timing (docs/timing_budget.md).
//
// The front-end's work is not FLOPs: it is byte loads, integer and f32 work per pixel, per
// feature and per iteration. Each front-end kernel measures the cost of one work unit of a
// stage (a remapped pixel, a FAST pixel, a full-depth LK call, a global-shift sample, a
// full-range stereo match) by running that stage's own inner function (RemapTable::Apply,
// ImagePyramid::Build, BestCornerInRect, TrackPoint, EstimateGlobalShift, MatchAlongRow) on
// synthetic input that forces its longest path (textured everywhere, every LK level to the
// iteration cap, the whole disparity range and the left-right search), with its inputs
// evicted from the caches first. The repetitions run interleaved with the measured frames,
// in the same run and under the same load. The bound of a stage is then
// (units at the capacities, op_model.hpp) x (the worst measured cost per unit).
//
// The reference kernels (f64 Cholesky, integer correlation, byte copy) measure the generic
// rates that a target file gives for another CPU (FLOP/s, pixel op/s, bytes/s).
// Host tool code: std::vector allowed.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "common/status.hpp"
#include "estimator/camera/calibration.hpp"
#include "estimator/frontend/frontend.hpp"

namespace swba::timing {

using NowFn = std::int64_t (*)() noexcept;

// One repetition of a kernel: its time [ns] and how many work units it did.
struct KernelRep {
  double ns = 0;
  double units = 0;
};

class FrontendKernels {
 public:
  FrontendKernels();
  ~FrontendKernels();
  // `raw`: a calibration that needs the remap (both tables are built from it).
  Status Init(const StereoCalibration& raw, const frontend::FrontendConfig& cfg, int width, int height);

  // Units: output pixels of the remap of both images (strided sources, as V4L2 buffers).
  KernelRep Remap(NowFn now);
  // Units: output pixels of levels 1..L-1.
  KernelRep Pyramid(NowFn now);
  // Units: pixels visited by BestCornerInRect over every cell of the image (FAST).
  KernelRep Fast(NowFn now);
  // Units: TrackPointScaled calls at full depth (every level to the iteration cap), with a
  // predicted scale (the template's dearer path).
  KernelRep Lk(NowFn now, int calls);
  // Units: samples of one EstimateGlobalShift search on the top level.
  KernelRep Shift(NowFn now);
  // Units: MatchAlongRow calls over the full range with the left-right search.
  KernelRep Match(NowFn now, int calls);
  // Units: relocalisations' descriptor work (one unit: kMaxFeatures train and kMaxRelocQuery
  // query BRIEF descriptors on level 1, and their mutual matching).
  KernelRep Brief(NowFn now);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reference rates (the target file's units).
// f64 FLOP/s: in-place Cholesky of the 54x54 reduced camera system (n^3/3 FLOPs), `inner`
// factorizations per repetition.
KernelRep CholeskyRef(NowFn now, int inner = 20);
// Pixel op/s: 7x7 integer correlation along rows, 5 ops per pixel pair.
KernelRep CorrelationRef(NowFn now, int features);
// Bytes/s: copy of two 752x480 images row by row (the pass-through path), bytes read + written.
KernelRep CopyRef(NowFn now, std::vector<std::uint8_t>* a, std::vector<std::uint8_t>* b);

extern volatile double g_kernel_sink;

}  // namespace swba::timing
