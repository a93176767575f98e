// swba_timing: the worst-case timing budget check to run before deploying.
//
//   swba_timing [--quick] [--budget-ms 50] [--rate-hz 20] [--target FILE] [--also-target FILE]...
//               [--plot FILE.svg] [--report-only] [--emulated] [--wall-clock]
//               [--second-core-share U] [--fit [--fit-out DIR] [--min-features N]
//               [--min-keyframes N] [--min-rate-hz HZ]]
//
// Drives every stage at its worst case (full window, full landmark pool, 300 features,
// the iteration caps, marginalization on every keyframe), measures p50 / p99.9 / max,
// computes an operation-count bound from the capacities, projects both onto the target
// CPU and prints PASS/FAIL with the margin. The last stdout line is one JSON object.
// Exit: 0 PASS (or --report-only, or emulated), 1 FAIL, 2 bad arguments, 3 a bound does not
// hold (bound < max or > 2 max for a stage or the frame; the projection is then not trusted).
// With --fit (timing_fit.hpp): for --target and every --also-target, the largest capacities
// that fit it (at its fit_rate_hz, else --rate-hz) are written as a config overlay
// DIR/<board>.yaml (DIR: config/targets) and read back through swba_fw's own config parser and check; exit 0 when
// written and checked, 1 when nothing fits at the floors, 3 when a full run's bounds are not
// trusted beyond what raising a single-kernel stage's cost to its measured worst case
// covers (timing_model.hpp FitHostCosts; nothing written), 4 when the overlay fails its
// own check.
#include <cstdio>
#include <cstdlib>
#include <algorithm>
#include <cstring>
#include <fstream>
#include <memory>
#include <sched.h>
#include <sys/stat.h>
#include <string>
#include <vector>

#include "firmware_like/app/config.hpp"
#include "firmware_like/report/svg_writer.hpp"
#include "icount_model.hpp"
#include "timing_fit.hpp"
#include "timing_model.hpp"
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

// Per-sample times of the front-end frames, the estimator's keyframe frames and the
// window solves, with the budget and the two bounds as horizontal reference lines.
bool WritePlot(const swba::timing::Report& r, const std::string& path) {
  namespace rp = swba::report;
  const char* names[] = {"fe_total", "estimator_keyframe", "window_ba"};
  const char* colors[] = {rp::color::kBlue, rp::color::kOrange, rp::color::kGreen};
  std::vector<std::vector<double>> xs(3), ys(3);
  std::vector<rp::XYSeries> series;
  std::vector<rp::RefLine> lines;
  std::vector<std::string> labels;
  labels.reserve(8);
  for (int i = 0; i < 3; ++i) {
    for (const swba::timing::StageResult& s : r.stages) {
      if (s.name != names[i]) continue;
      ys[static_cast<std::size_t>(i)] = s.ms;
      for (std::size_t k = 0; k < s.ms.size(); ++k) xs[static_cast<std::size_t>(i)].push_back(static_cast<double>(k));
      char b[96];
      std::snprintf(b, sizeof(b), "%s bound %.1f ms", names[i], s.bound_ms);
      labels.push_back(b);
      rp::RefLine l;
      l.vertical = false;
      l.value = s.bound_ms;
      l.color = colors[i];
      l.label = labels.back().c_str();
      if (i < 2) lines.push_back(l);
    }
  }
  for (int i = 0; i < 3; ++i) {
    rp::XYSeries s;
    s.x = xs[static_cast<std::size_t>(i)].data();
    s.y = ys[static_cast<std::size_t>(i)].data();
    s.n = xs[static_cast<std::size_t>(i)].size();
    s.label = names[i];
    s.color = colors[i];
    s.style = rp::SeriesStyle::kMarkers;
    s.marker_size = 2.0;
    series.push_back(s);
  }
  char budget[64];
  std::snprintf(budget, sizeof(budget), "budget %.0f ms", r.budget_ms);
  rp::RefLine b;
  b.vertical = false;
  b.value = r.budget_ms;
  b.label = budget;
  lines.push_back(b);
  rp::XYPlotConfig cfg;
  cfg.axes.title = r.emulated ? "swba_timing (EMULATED: times meaningless)" : "swba_timing: worst-case stages, this machine";
  cfg.axes.x_label = "sample (frame or solve)";
  cfg.axes.y_label = "time [ms]";
  cfg.width_px = 900;
  cfg.ref_lines = lines.data();
  cfg.n_ref_lines = lines.size();
  return rp::WriteXYPlot(path.c_str(), cfg, series.data(), series.size()).ok();
}

void Usage() {
  std::fprintf(stderr,
               "usage: swba_timing [--quick] [--budget-ms MS] [--rate-hz HZ] [--target FILE]\n"
               "                   [--also-target FILE]... [--plot FILE.svg] [--report-only] [--emulated]\n"
               "                   [--wall-clock] [--second-core-share U] [--fit [--fit-out DIR]\n"
               "                   [--min-features N] [--min-keyframes N] [--min-rate-hz HZ]]\n"
               "  targets: %s/config/targets/{host,cortex-a72-1.5ghz,cortex-a53-1.2ghz}.txt\n",
               SWBA_SOURCE_DIR);
}

// A path under the source tree relative to it (the overlay's header stays the same on
// every checkout).
std::string Relative(const std::string& p) {
  const std::string root = std::string(SWBA_SOURCE_DIR) + "/";
  return p.compare(0, root.size(), root) == 0 ? p.substr(root.size()) : p;
}

struct FitArgs {
  bool fit = false;
  std::string out_dir;  // default: <source>/config/targets
  swba::timing::FitOptions options;
};

// --fit for one target: the search, the overlay <out_dir>/<board>.yaml, and its check
// through swba_fw's parser.
int FitTarget(const swba::timing::Report& r, const swba::timing::Target& target, const FitArgs& a, int argc,
              char** argv) {
  namespace tm = swba::timing;
  const std::string board = tm::BoardName(target.name);
  const std::string out =
      (a.out_dir.empty() ? std::string(SWBA_SOURCE_DIR) + "/config/targets" : a.out_dir) + "/" + board + ".yaml";
  tm::UnitCosts host;
  std::vector<std::string> raised;
  (void)tm::FitHostCosts(r, &host, &raised);
  for (const std::string& n : raised) std::fprintf(stdout, "fit: %s\n", n.c_str());
  const tm::UnitCosts costs = tm::RoundedCosts(tm::ProjectHostCosts(r, host, target));
  tm::FitOptions fo = a.options;
  if (target.fit_rate_hz > 0) fo.rate_hz = target.fit_rate_hz;
  fo.mem_slowdown = r.second_core.enabled ? tm::MemSlowdown(r.second_core.dram_share) : 1.0;
  const tm::FitResult fit = tm::Fit(tm::ToolShape(), costs, fo);
  std::fputs(tm::FormatFit(fit, board).c_str(), stdout);
  if (!fit.fit) {
    std::fprintf(stdout, "fit: nothing fits %s at the floors: no overlay written\n", board.c_str());
    return 1;
  }
  std::string cmd = "swba_timing";
  for (int i = 1; i < argc; ++i) cmd += " " + Relative(argv[i]);
  char line[400];
  std::vector<std::string> prov;
  prov.push_back("generated by: " + cmd);
  std::snprintf(line, sizeof(line), "target %s (%s): %.3g FLOP/s, %.3g pixel op/s, %.3g B/s; host: %.3g FLOP/s, %.3g pixel op/s, %.3g B/s%s",
                target.name.c_str(), Relative(target.source).c_str(), target.flops_per_s, target.pixel_ops_per_s,
                target.mem_bytes_per_s, r.host_flops_per_s, r.host_pixel_ops_per_s, r.host_mem_bytes_per_s,
                r.emulated ? " (EMULATED: figures meaningless)" : (a.options.quick_run ? " (--quick: correctness only)" : ""));
  prov.push_back(line);
  std::snprintf(line, sizeof(line), "second core: %.0f%% of the DRAM bandwidth (memory-bound stage fe_pyramid x %.2f)",
                100.0 * (r.second_core.enabled ? r.second_core.dram_share : 0.0), fo.mem_slowdown);
  prov.push_back(line);
  const std::string yaml =
      tm::OverlayYaml(fit, costs, r.second_core.enabled ? r.second_core.dram_share : 0.0, board, prov);
  if (!a.out_dir.empty()) (void)mkdir(a.out_dir.c_str(), 0755);
  {
    std::ofstream f(out);
    f << yaml;
    if (!f) {
      std::fprintf(stderr, "swba_timing: cannot write %s\n", out.c_str());
      return 2;
    }
  }
  // Read back as swba_fw reads a config: the overlay parses and passes its own check.
  auto tree = std::make_unique<swba::app::ConfigTree>();
  swba::app::AppConfig cfg;
  swba::app::ConfigError err;
  const swba::Status st = swba::app::LoadConfig(out.c_str(), tree.get(), &cfg, &err);
  if (!st.ok()) {
    std::fprintf(stdout, "fit: overlay %s FAILS its check: %s\n", out.c_str(), err.text);
    return 4;
  }
  const tm::StageBounds b = tm::WorstCase(swba::app::TimingShape(cfg), cfg.timing.cost_ns,
                                          tm::MemSlowdown(cfg.timing.dram_share));
  std::fprintf(stdout, "fit: wrote %s; read back by swba_fw's parser: timing.target %s, worst-case frame %.3f ms <= budget %.3f ms: ok\n",
               out.c_str(), cfg.timing.target, b.frame, cfg.BudgetMs());
  return 0;
}

// --fit: every target of the run (--target, then each --also-target) from the same costs.
int RunFit(const swba::timing::Report& r, const std::vector<swba::timing::Target>& extra, const FitArgs& a, int argc,
           char** argv) {
  swba::timing::UnitCosts host;
  std::vector<std::string> raised;
  if (!r.emulated && !a.options.quick_run && !swba::timing::FitHostCosts(r, &host, &raised)) {
    std::fprintf(stderr, "swba_timing: --fit: the bounds are not trusted in this run: no overlay written: exit 3\n");
    return 3;
  }
  int rc = FitTarget(r, r.target, a, argc, argv);
  for (const swba::timing::Target& t : extra) rc = std::max(rc, FitTarget(r, t, a, argc, argv));
  return rc;
}

}  // namespace

int main(int argc, char** argv) {
  swba::timing::RunOptions o;
  std::string target_path = std::string(SWBA_SOURCE_DIR) + "/config/targets/cortex-a72-1.5ghz.txt";
  std::string plot_path;
  std::vector<std::string> also_targets;
  bool report_only = false, budget_given = false, rate_given = false;
  FitArgs fit;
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
      rate_given = true;
    } else if (a == "--target") {
      target_path = value();
    } else if (a == "--also-target") {
      also_targets.push_back(value());
    } else if (a == "--plot") {
      plot_path = value();
    } else if (a == "--report-only") {
      report_only = true;
    } else if (a == "--wall-clock") {
      o.wall_clock = true;
    } else if (a == "--emulated") {
      o.emulated = true;
    } else if (a == "--second-core-share") {
      o.second_core.dram_share = std::atof(value());
      o.second_core.enabled = o.second_core.dram_share > 0.0;
      if (o.second_core.dram_share < 0.0 || o.second_core.dram_share > 0.9) {
        Usage();
        return 2;
      }
    } else if (a == "--fit") {
      fit.fit = true;
    } else if (a == "--fit-out") {
      fit.out_dir = value();
    } else if (a == "--min-features") {
      fit.options.min_features = std::atoi(value());
    } else if (a == "--min-keyframes") {
      fit.options.min_keyframes = std::atoi(value());
    } else if (a == "--min-rate-hz") {
      fit.options.min_rate_hz = std::atof(value());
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
  fit.options.rate_hz = 1000.0 / o.budget_ms;
  fit.options.quick_run = o.quick;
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

  std::vector<swba::timing::Target> extra;
  for (const std::string& path : also_targets) {
    swba::timing::Target t;
    if (!swba::timing::LoadTarget(path, &t, &error)) {
      std::fprintf(stderr, "swba_timing: %s\n", error.c_str());
      return 2;
    }
    extra.push_back(t);
  }
  const swba::timing::Report r = swba::timing::Run(o);
  std::fputs(swba::timing::FormatReport(r).c_str(), stdout);
  for (const swba::timing::Target& t : extra) {
    const swba::timing::Projection p = swba::timing::ProjectOnto(r, t);
    // The target's own rate (fit_rate_hz) sets its budget unless --budget-ms / --rate-hz did.
    const double budget = t.fit_rate_hz > 0 && !budget_given && !rate_given ? 1000.0 / t.fit_rate_hz : r.budget_ms;
    const double margin = budget - p.frame_ms;
    std::fprintf(stdout, "also projected to %s: %.3f ms against a budget of %.1f ms: %s, margin %.3f ms (%.0f%% of the budget)\n",
                 p.name.c_str(), p.frame_ms, budget, r.emulated ? "N/A (emulated)" : (margin >= 0 ? "PASS" : "FAIL"),
                 margin, 100.0 * margin / budget);
    std::fprintf(stdout, "  (without the work caps: %.3f ms: the caps make it %.2fx)\n", p.uncapped_frame_ms,
                 p.uncapped_frame_ms > 0 ? p.frame_ms / p.uncapped_frame_ms : 0.0);
    std::fputs(swba::timing::SecondCoreText(r, t).c_str(), stdout);
  }
  // The instruction-count projection beside the rate model's, for the A72 and the A53.
  std::fputs(swba::timing::FormatIcountComparison(r, SWBA_SOURCE_DIR).c_str(), stdout);
  if (!plot_path.empty()) {
    const bool ok = WritePlot(r, plot_path);
    std::fprintf(stdout, "plot: %s %s\n", plot_path.c_str(), ok ? "written" : "FAILED");
  }
  std::fprintf(stdout, "%s\n", r.json.c_str());
  std::fflush(stdout);
  if (fit.fit) {
    const int rc = RunFit(r, extra, fit, argc, argv);
    std::fflush(stdout);
    return rc;
  }
  if (report_only || r.emulated) return 0;
  if (!r.bounds_valid) {
    std::fprintf(stderr, "swba_timing: bound violated (see the notes): exit 3\n");
    return 3;
  }
  return r.pass ? 0 : 1;
}
