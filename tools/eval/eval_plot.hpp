// swba_eval's SVG page: the trajectories in a top view (the estimate as evaluated: relative
// to its first pose and aligned) and the position error over the distance travelled.
// Drawn with firmware_like/report (report_plots.hpp, svg_writer.hpp). Host code.
#pragma once

#include <cstddef>

#include "common/status.hpp"
#include "firmware_like/report/pose_matrix.hpp"
#include "firmware_like/report/report_plots.hpp"

namespace swba::tools {

struct EvalPlotInput {
  const report::Mat34* gt = nullptr;      // every ground-truth frame, relative
  std::size_t n_gt = 0;
  const report::Mat34* est = nullptr;     // estimated poses, relative and aligned
  const std::size_t* frame = nullptr;     // ground-truth frame of each estimated pose
  std::size_t n_est = 0;
  report::PlotPlane plane = report::PlotPlane::kXZ;
  const char* title = "swba_eval";
  const char* summary = "";               // one line of figures under the title
};

Status WriteEvalPlot(const char* path, const EvalPlotInput& in);

}  // namespace swba::tools
