// The global correction's figures in the run report (after Shutdown: these allocate):
// the corrected keyframes' ATE against the published stream's, the solves' times against
// the graph's size, and the loop closures for the report's trajectory plot.
#pragma once

#include <cstddef>
#include <cstdint>

#include "firmware_like/app/app.hpp"
#include "firmware_like/report/run_report.hpp"

namespace swba::app {

struct CorrectionFigures {
  bool enabled = false;
  std::uint32_t keyframes = 0;        // graph nodes with ground truth
  std::uint32_t loops = 0;            // loop edges
  double keyframes_ate_before_m = report::kNotMeasured;  // the keyframes' window estimates, published frame (SE3-aligned)
  double keyframes_ate_after_m = report::kNotMeasured;   // the graph's poses after the final solve (SE3-aligned)
  double keyframes_ate_after_unaligned_m = report::kNotMeasured;  // the same without alignment
  double map_ate_m = report::kNotMeasured;  // every frame's window pose (the corrected map's frame, causal)
  double solve_ms_max = report::kNotMeasured;   // posted corrections only [ms]
  double solve_cpu_ms_max = report::kNotMeasured;  // the same in the thread's CPU time [ms]
  std::uint32_t posted_solves = 0;            // solves of posted corrections (the final one not)
  std::uint32_t solves_overlapping_loop = 0;  // posted solves still running when a later loop's keyframe arrived
  std::uint32_t solves_overlapping_loop_cpu = 0;  // the same had each lasted its CPU time (an unshared core)
  double loop_wait_ms_max = report::kNotMeasured;  // longest from a loop's keyframe arriving to its verification [ms]
  // For the trajectory plot: (match, query) indices into the report's truth arrays.
  std::uint32_t* loop_pairs = nullptr;
  std::size_t n_loop_pairs = 0;
};

// `t_truth` (m stamps, increasing) are the report's frames with ground truth.
void ComputeCorrectionFigures(const App& app, const std::int64_t* t_truth, std::size_t m, CorrectionFigures* out) noexcept;
void FreeCorrectionFigures(CorrectionFigures* f) noexcept;
void PrintCorrectionSummary(const App& app, const CorrectionFigures& f) noexcept;
void AddCorrectionFields(const App& app, const CorrectionFigures& f, report::JsonFields* x) noexcept;

}  // namespace swba::app
