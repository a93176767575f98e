// Calibration micro-kernels of swba_timing (docs/timing_budget.md).
//
// Each front-end kernel is a copy of the shape of one stage's inner loop (same data types,
// same loads and arithmetic, same memory layout), forced onto its longest path (no early
// exits: every FAST pixel through the full circle, every LK level to the iteration cap,
// every ZNCC probe with its normalization). It measures the cost of one work unit of that
// stage (a remapped pixel, a FAST pixel, a full-depth LK call, a ZNCC probe, ...) on this
// machine, in the same run and under the same load as the stage itself. The bound of a
// stage is then (units at the capacities) x (cost per unit), see op_model.hpp.
//
// The reference kernels (f64 Cholesky, integer correlation, byte copy) measure the generic
// rates that a target file gives for another CPU (FLOP/s, pixel op/s, bytes/s): the
// projection assumes a stage runs at the same fraction of its kind's reference rate there.
// Host tool code: std::vector allowed.
#pragma once

#include <cstdint>
#include <vector>

namespace swba::timing {

using NowFn = std::int64_t (*)() noexcept;

// One repetition of a kernel: its time [ns] and how many work units it did.
struct KernelRep {
  double ns = 0;
  double units = 0;
};

class FrontendKernels {
 public:
  // Image size of the stage (752x480 in the tool), pyramid levels, LK patch iterations.
  void Init(int width, int height, int levels, int lk_iterations, int lk_patch, int stereo_half,
            int max_disparity, int shift_radius, int shift_stride);

  // Units: output pixels of a full remap of two images (Rectifier::Apply, dense table).
  KernelRep Remap(NowFn now);
  // Units: output pixels of levels 1..L-1 (ImagePyramid::Build).
  KernelRep Pyramid(NowFn now);
  // Units: pixels through the full FAST-9 test and BestCornerInRect's update; one rep
  // scores `rows` image rows.
  KernelRep Fast(NowFn now, int rows);
  // Units: TrackPoint calls at full depth (every level, every iteration).
  KernelRep Lk(NowFn now, int calls);
  // Units: samples of the exhaustive global-shift search (EstimateGlobalShift): one rep
  // is one full search on the top level.
  KernelRep Shift(NowFn now);
  // Units: ZNCC probes (7x7 integer sums + the double normalization + the score passes).
  KernelRep Zncc(NowFn now, int features);

  int width() const { return w_; }
  int height() const { return h_; }

 private:
  int w_ = 0, h_ = 0, levels_ = 0, lk_iterations_ = 0, lk_patch_ = 0, half_ = 0, max_d_ = 0;
  int shift_r_ = 0, shift_stride_ = 0;
  int phase_ = 0;  // varies the positions between reps
  std::vector<std::uint8_t> src_[2], dst_[2];
  std::vector<std::int32_t> tap_;
  std::vector<std::uint16_t> frac_;
  std::vector<std::uint8_t> pyr_[2];  // two pyramids (from / to), levels contiguous
  std::vector<int> level_offset_;
  std::vector<std::uint8_t> mask_;
  std::vector<float> scores_;
};

// Reference rates (the target file's units).
// f64 FLOP/s: in-place Cholesky of the 54x54 reduced camera system (n^3/3 FLOPs).
KernelRep CholeskyRef(NowFn now);
// Pixel op/s: 7x7 integer correlation along rows, 5 ops per pixel pair.
KernelRep CorrelationRef(NowFn now, int features);
// Bytes/s: copy of two 752x480 images row by row (the pass-through path), bytes read + written.
KernelRep CopyRef(NowFn now, std::vector<std::uint8_t>* a, std::vector<std::uint8_t>* b);

extern volatile double g_kernel_sink;

}  // namespace swba::timing
