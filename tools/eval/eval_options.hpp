// swba_eval's command line: parsing and range checks, apart from main() so the tests can
// call them. A bad value is exit code 2 with one line naming the option and what it accepts.
#pragma once

#include <string>

#include "firmware_like/report/trajectory_file.hpp"
#include "firmware_like/report/trajectory_metrics.hpp"

namespace swba::tools {

inline constexpr long long kMaxEvalDelta = 100000;  // --delta upper bound [frames]

struct EvalOptions {
  const char* gt_path = nullptr;   // GT (first positional argument)
  const char* est_path = nullptr;  // EST (second)
  report::TrajectoryFormat gt_format = report::TrajectoryFormat::kAuto;   // --gt-format
  report::TrajectoryFormat est_format = report::TrajectoryFormat::kAuto;  // --est-format
  report::AlignMode align = report::AlignMode::kNone;                     // --align
  report::MatchMode match = report::MatchMode::kAuto;                     // --match
  long long delta_frames = 1;      // --delta N: RPE from frame f to f + N
  double max_dt_s = 0.01;          // --max-dt S: largest stamp difference of a match [s]
  const char* json_path = nullptr;  // --json FILE: the JSON line, also written to FILE
  const char* svg_path = nullptr;   // --svg FILE: trajectories and error over distance
  const char* plane = nullptr;      // --plane xy|xz|yz (null: xz for KITTI files, else xy)
  bool quiet = false;               // --quiet: only the JSON line on stdout
};

// The usage text (several lines, ending in a newline).
const char* EvalUsage() noexcept;

// Parses argv. Returns 0, or 2 with a one-line message in *error. "--help" is 2 as well,
// with an empty message.
int ParseEvalOptions(int argc, const char* const* argv, EvalOptions* out, std::string* error);

}  // namespace swba::tools
