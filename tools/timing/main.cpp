// swba_timing: the worst-case timing budget check to run before deploying.
//
//   swba_timing [--quick] [--budget-ms 50] [--rate-hz 20] [--target FILE] [--plot FILE.svg]
//               [--report-only] [--emulated]
//
// Drives every stage at its worst case (full window, full landmark pool, 300 features,
// the iteration caps, marginalization on every keyframe), measures p50 / p99.9 / max,
// computes an operation-count bound from the capacities, projects both onto the target
// CPU and prints PASS/FAIL with the margin. The last stdout line is one JSON object.
// Exit: 0 PASS (or --report-only, or emulated), 1 FAIL, 2 bad arguments.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sched.h>
#include <string>

#include "timing_run.hpp"

namespace {

// Under qemu-user an aarch64 binary sees the x86 host's /proc/cpuinfo.
bool LooksEmulated() {
#if defined(__aarch64__) || defined(__arm__)
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.find("GenuineIntel") != std::string::npos || line.find("AuthenticAMD") != std::string::npos) {
      return true;
    }
  }
#endif
  return false;
}

void Usage() {
  std::fprintf(stderr,
               "usage: swba_timing [--quick] [--budget-ms MS] [--rate-hz HZ] [--target FILE]\n"
               "                   [--plot FILE.svg] [--report-only] [--emulated]\n"
               "  targets: %s/config/targets/{host,cortex-a72-1.5ghz,cortex-a53-1.2ghz}.txt\n",
               SWBA_SOURCE_DIR);
}

}  // namespace

int main(int argc, char** argv) {
  swba::timing::RunOptions o;
  std::string target_path = std::string(SWBA_SOURCE_DIR) + "/config/targets/cortex-a72-1.5ghz.txt";
  std::string plot_path;
  bool report_only = false, budget_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        Usage();
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--quick") {
      o.quick = true;
    } else if (a == "--budget-ms") {
      o.budget_ms = std::atof(value());
      budget_given = true;
    } else if (a == "--rate-hz") {
      o.rate_hz = std::atof(value());
    } else if (a == "--target") {
      target_path = value();
    } else if (a == "--plot") {
      plot_path = value();
    } else if (a == "--report-only") {
      report_only = true;
    } else if (a == "--emulated") {
      o.emulated = true;
    } else {
      Usage();
      return 2;
    }
  }
  if (!(o.rate_hz > 0.0) || !(o.budget_ms > 0.0)) {
    Usage();
    return 2;
  }
  if (!budget_given) o.budget_ms = 1000.0 / o.rate_hz;
  std::string error;
  if (!swba::timing::LoadTarget(target_path, &o.target, &error)) {
    std::fprintf(stderr, "swba_timing: %s\n", error.c_str());
    return 2;
  }
  o.emulated = o.emulated || LooksEmulated();
  if (o.quick || o.emulated) {
    o.frontend_frames = 16;
    o.tracking_solves = 20;
    o.ba_solves = 4;
    o.marginalizations = 20;
    o.window_frames = 12;
  }
  // One core: the budget is for one core of the board.
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  (void)sched_setaffinity(0, sizeof(set), &set);

  const swba::timing::Report r = swba::timing::Run(o);
  std::fputs(swba::timing::FormatReport(r).c_str(), stdout);
  if (!plot_path.empty()) {
    std::fprintf(stdout, "plot: not written (the SVG writer is not merged yet): %s\n", plot_path.c_str());
  }
  std::fprintf(stdout, "%s\n", r.json.c_str());
  std::fflush(stdout);
  if (report_only || r.emulated) return 0;
  return r.pass ? 0 : 1;
}
