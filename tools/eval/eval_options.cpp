#include "eval_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace swba::tools {

const char* EvalUsage() noexcept {
  return "usage: swba_eval GT EST [--align none|scale|6dof|7dof] [--delta N] [--json FILE] [--svg FILE]\n"
         "                 [--gt-format F] [--est-format F] [--match auto|frame|time] [--max-dt S]\n"
         "                 [--plane xy|xz|yz] [--quiet]\n"
         "  GT, EST         trajectory files: KITTI (12 or 13 numbers per line), TUM (t x y z qx qy qz qw)\n"
         "                  or EuRoC CSV (t[ns], p, q_wxyz, ...); F = auto (default), kitti, tum, euroc\n"
         "  --align A       none (default), scale, 6dof (SE(3), Umeyama), 7dof (Sim(3), Umeyama)\n"
         "  --delta N       RPE from frame f to frame f + N, N in [1, 100000] (default 1)\n"
         "  --match M       by frame (KITTI) or by time (both files stamped); auto picks (default)\n"
         "  --max-dt S      largest stamp difference of a time match, S in [0, 1] s (default 0.01)\n"
         "  --json FILE     also write the JSON line (always the last stdout line) to FILE\n"
         "  --svg FILE      trajectories (top view) and position error over distance\n"
         "  --plane P       the top view's axes (default xz for KITTI files, else xy)\n";
}

namespace {

bool ParseLong(const char* text, long long lo, long long hi, long long* out) {
  if (text == nullptr || text[0] == '\0') return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  if (*end != '\0' || errno == ERANGE || v < lo || v > hi) return false;
  *out = v;
  return true;
}

bool ParseSeconds(const char* text, double lo, double hi, double* out) {
  if (text == nullptr || text[0] == '\0') return false;
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (*end != '\0' || !std::isfinite(v) || v < lo || v > hi) return false;
  *out = v;
  return true;
}

}  // namespace

int ParseEvalOptions(int argc, const char* const* argv, EvalOptions* out, std::string* error) {
  error->clear();
  EvalOptions o;
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const char* value = i + 1 < argc ? argv[i + 1] : nullptr;
    auto bad = [&](const char* accepted) {
      *error = a + " " + (value != nullptr ? value : "(none)") + ": " + accepted;
      return 2;
    };
    if (a == "--help" || a == "-h") return 2;
    if (a == "--quiet") {
      o.quiet = true;
      continue;
    }
    if (a.rfind("--", 0) != 0) {
      if (positional == 0) o.gt_path = argv[i];
      if (positional == 1) o.est_path = argv[i];
      if (++positional > 2) {
        *error = "one ground truth and one estimate, got a third file " + a;
        return 2;
      }
      continue;
    }
    if (value == nullptr) {
      *error = a + " needs a value (or is unknown)";
      return 2;
    }
    ++i;
    if (a == "--align") {
      if (!report::ParseAlignMode(value, &o.align)) return bad("accepted: none, scale, 6dof, 7dof");
    } else if (a == "--delta") {
      if (!ParseLong(value, 1, kMaxEvalDelta, &o.delta_frames)) return bad("accepted: an integer in [1, 100000]");
    } else if (a == "--gt-format" || a == "--est-format") {
      report::TrajectoryFormat* f = a == "--gt-format" ? &o.gt_format : &o.est_format;
      if (!report::ParseTrajectoryFormat(value, f)) return bad("accepted: auto, kitti, tum, euroc");
    } else if (a == "--match") {
      const std::string m = value;
      if (m == "auto") o.match = report::MatchMode::kAuto;
      else if (m == "frame") o.match = report::MatchMode::kFrame;
      else if (m == "time") o.match = report::MatchMode::kTime;
      else return bad("accepted: auto, frame, time");
    } else if (a == "--max-dt") {
      if (!ParseSeconds(value, 0.0, 1.0, &o.max_dt_s)) return bad("accepted: a number of seconds in [0, 1]");
    } else if (a == "--json") {
      o.json_path = value;
    } else if (a == "--svg") {
      o.svg_path = value;
    } else if (a == "--plane") {
      const std::string p = value;
      if (p != "xy" && p != "xz" && p != "yz") return bad("accepted: xy, xz, yz");
      o.plane = value;
    } else {
      *error = "unknown option " + a;
      return 2;
    }
  }
  if (positional < 2) {
    *error = "needs the ground-truth file and the estimate file";
    return 2;
  }
  *out = o;
  return 0;
}

}  // namespace swba::tools
