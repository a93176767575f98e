// swba_multigrid: the multigrid error-state bundle adjustment against plain LM (BaSolver)
// on the same problems (docs/multigrid.md). For each problem: a long BaSolver run gives the
// optimum and, from its cost after every step, the time and iterations to come within
// --rel of it; then the multigrid solver runs to the same target with each inner solver.
//
//   swba_multigrid [--sizes 50,100,...] [--lm-max N] [--mg-max N] [--rel 1e-6]
//                  [--points FILE] [--svg FILE] [--no-gtsam] [--data DIR]
// --points appends "keyframes method seconds" lines; --svg plots every point of that file
// (so that runs over different sizes make one figure), or of this run without --points.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "estimator/ba/solver.hpp"
#include "gtsam_io.hpp"
#include "loop_problem.hpp"
#include "mg_solver.hpp"
#include "svg_plot.hpp"

using namespace swba;

namespace {

using Clock = std::chrono::steady_clock;

double CostOf(const BaProblem& p) {
  double c = 0.0;
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& o = p.observations[a];
    Vec3 uvu;
    if (!o.active || !p.camera.ProjectWorld(p.poses[o.pose], p.landmarks[o.landmark], &uvu).ok()) continue;
    c += 0.5 * ((uvu - o.z) / p.sigma_px).squaredNorm();
  }
  return c;
}

// BaSolver's deadline clock doubles as a probe: it is read at the top of every iteration,
// after each linear solve and after each accepted step, with the poses and landmarks in the
// problem's arrays. Each read records the cost; the probe's own time is subtracted.
struct LmProbe {
  const BaProblem* p = nullptr;
  Clock::time_point t0;
  double overhead = 0.0, last_cost = -1.0;
  int solves = 0;
  bool expect_top = true;
  std::vector<mg::MgTracePoint> trace;
};

std::int64_t ProbeNow(void* ctx) {
  LmProbe& pr = *static_cast<LmProbe*>(ctx);
  const auto enter = Clock::now();
  const double c = CostOf(*pr.p);
  if (c != pr.last_cost) {
    pr.expect_top = true;  // the read after an accepted step
  } else if (pr.expect_top) {
    pr.expect_top = false;
  } else {
    ++pr.solves;  // the read after a linear solve
    pr.expect_top = true;
  }
  pr.last_cost = c;
  const double t = std::chrono::duration<double>(enter - pr.t0).count() - pr.overhead;
  pr.trace.push_back({t, c, pr.solves, 0});
  pr.overhead += std::chrono::duration<double>(Clock::now() - enter).count();
  return 0;
}

struct Reach {
  double seconds = -1.0;  // < 0: not reached
  int iterations = 0, inner = 0;
};
Reach FirstBelow(const std::vector<mg::MgTracePoint>& tr, double target) {
  for (const auto& t : tr) {
    if (t.cost <= target) return {t.seconds, t.iterations, t.inner};
  }
  return {};
}

struct LmResult {
  double optimum = 0.0, seconds = 0.0;
  int iterations = 0;
  std::vector<mg::MgTracePoint> trace;
};
LmResult RunLm(synth::Problem prob) {
  BaProblem p = prob.View();
  SolverCapacity cap;
  cap.max_poses = p.num_poses;
  cap.max_landmarks = p.num_landmarks;
  cap.max_observations = p.num_observations;
  std::vector<unsigned char> mem(BaSolver::BytesNeeded(cap));
  Arena arena(mem.data(), mem.size());
  BaSolver solver;
  if (!solver.Init(cap, &arena).ok()) std::abort();
  LmProbe probe;
  probe.p = &p;
  SolverOptions o;
  o.max_iterations = 100;
  o.cost_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.step_tolerance = 1e-14;
  o.now = ProbeNow;
  o.now_ctx = &probe;
  o.deadline_ns = INT64_MAX;
  probe.t0 = Clock::now();
  const SolverSummary s = solver.Solve(&p, o);
  LmResult r;
  r.seconds = std::chrono::duration<double>(Clock::now() - probe.t0).count() - probe.overhead;
  r.optimum = CostOf(p);
  r.iterations = s.iterations;
  r.trace = probe.trace;
  r.trace.insert(r.trace.begin(), {0.0, s.initial_cost, 0, 0});
  return r;
}

mg::MgStats RunMg(synth::Problem prob, const std::vector<double>& times, mg::InnerSolver inner, double target,
                  int max_iterations, double forcing) {
  BaProblem p = prob.View();
  mg::MgOptions o;
  o.inner = inner;
  o.target_cost = target;
  o.max_iterations = max_iterations;
  o.forcing = forcing;
  const auto t0 = Clock::now();
  mg::MgSolver s(p, times, o);
  const double setup = std::chrono::duration<double>(Clock::now() - t0).count();
  mg::MgStats st = s.Solve(&p);
  for (auto& t : st.trace) t.seconds += setup;  // the patterns are part of the method's time
  return st;
}

struct Row {
  std::string name;
  int n = 0;
  std::size_t landmarks = 0, observations = 0;
  double optimum = 0.0;
  bool optimum_from_lm = false;
  Reach lm;
  Reach mgr[4];
  mg::MgStats mgs[4];
};

const mg::InnerSolver kInner[4] = {mg::InnerSolver::kMultigridPcg, mg::InnerSolver::kJacobiPcg,
                                   mg::InnerSolver::kVCycle, mg::InnerSolver::kSparseCholesky};

Row RunCase(const std::string& name, const synth::Problem& prob, const std::vector<double>& times, bool lm,
            double rel) {
  Row row;
  row.name = name;
  row.n = static_cast<int>(prob.poses.size());
  row.landmarks = prob.landmarks.size();
  row.observations = prob.observations.size();
  if (lm) {
    const LmResult r = RunLm(prob);
    row.optimum = r.optimum;
    row.optimum_from_lm = true;
    row.lm = FirstBelow(r.trace, r.optimum * (1.0 + rel));
  } else {
    // No LM reference at this size: the optimum of a long, tightly solved multigrid run.
    const mg::MgStats ref = RunMg(prob, times, mg::InnerSolver::kMultigridPcg, 0.0, 60, 1e-8);
    row.optimum = ref.final_cost;
  }
  const double target = row.optimum * (1.0 + rel);
  for (int k = 0; k < 4; ++k) {
    if (kInner[k] == mg::InnerSolver::kSparseCholesky && !lm) continue;  // as slow as plain LM
    row.mgs[k] = RunMg(prob, times, kInner[k], target, 60, 1e-2);
    row.mgr[k] = FirstBelow(row.mgs[k].trace, target);
  }
  return row;
}

void PrintRow(const Row& r) {
  auto cell = [](const Reach& x, bool inner) {
    static char buf[5][64];
    static int k = 0;
    char* b = buf[k++ % 5];
    if (x.seconds < 0) std::snprintf(b, 64, "not reached");
    else if (inner) std::snprintf(b, 64, "%8.3f s %3d it %5d in", x.seconds, x.iterations, x.inner);
    else std::snprintf(b, 64, "%8.3f s %3d it", x.seconds, x.iterations);
    return b;
  };
  const mg::MgStats& m = r.mgs[0];
  const double busy = m.t_linearize + m.t_schur + m.t_summary + m.t_inner + m.t_candidate;
  auto pct = [&](double t) { return busy > 0 ? 100.0 * t / busy : 0.0; };
  std::printf("| %s | %d | %zu | %zu | %.10g%s | %s | %s | %s | %s | %s | %.0f/%.0f/%.0f/%.0f/%.0f | %.3f | %.3f |\n",
              r.name.c_str(), r.n, r.landmarks, r.observations, r.optimum, r.optimum_from_lm ? "" : " (mg)",
              r.optimum_from_lm ? cell(r.lm, false) : "-", cell(r.mgr[0], true), cell(r.mgr[1], true),
              cell(r.mgr[2], true), r.optimum_from_lm ? cell(r.mgr[3], false) : "-", pct(m.t_linearize), pct(m.t_schur), pct(m.t_summary),
              pct(m.t_inner), pct(m.t_candidate), r.mgs[0].MeanFactor(), r.mgs[2].MeanFactor());
  std::fflush(stdout);
}

std::vector<int> ParseSizes(const char* s) {
  std::vector<int> v;
  while (*s != '\0') {
    v.push_back(std::atoi(s));
    const char* c = std::strchr(s, ',');
    if (c == nullptr) break;
    s = c + 1;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes = {50, 100, 200, 400};
  int lm_max = 400;
  double rel = 1e-6;
  std::string svg, points, data = SWBA_SHARED_DATA_DIR;
  bool gtsam = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sizes" && i + 1 < argc) sizes = ParseSizes(argv[++i]);
    else if (a == "--lm-max" && i + 1 < argc) lm_max = std::atoi(argv[++i]);
    else if (a == "--rel" && i + 1 < argc) rel = std::atof(argv[++i]);
    else if (a == "--svg" && i + 1 < argc) svg = argv[++i];
    else if (a == "--points" && i + 1 < argc) points = argv[++i];
    else if (a == "--data" && i + 1 < argc) data = argv[++i];
    else if (a == "--no-gtsam") gtsam = false;
    else {
      std::fprintf(stderr, "usage: swba_multigrid [--sizes a,b,..] [--lm-max N] [--rel R] [--points F] [--svg F] [--no-gtsam] [--data D]\n");
      return 2;
    }
  }
  std::printf("time and iterations (linear solves; in = inner iterations) to reach cost <= optimum (1 + %g)\n", rel);
  std::printf("| problem | poses | landmarks | obs | optimum | plain LM | MG-PCG | Jacobi-PCG | V-cycle | sparse Cholesky | MG-PCG time %% lin/schur/summary/inner/cand | MG-PCG factor/it | V-cycle factor |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<Row> rows;
  if (gtsam) {
    const std::string d = data + "/gtsam_stereo_vo/";
    synth::Problem real;
    const auto rep = synth::ReadGtsam(d + "VO_calibration.txt", d + "VO_camera_poses_large.txt",
                                      d + "VO_stereo_factors_large.txt", &real);
    if (!rep.status.ok()) {
      std::printf("gtsam_stereo_vo skipped: %s\n", rep.status.ToText().c_str);
    } else {
      std::vector<double> times;
      for (std::size_t i = 0; i < real.poses.size(); ++i) times.push_back(static_cast<double>(i));
      PrintRow(RunCase("gtsam_stereo_vo", real, times, true, rel));
    }
  }
  for (int n : sizes) {
    mg::LoopConfig cfg;
    cfg.num_keyframes = n;
    const mg::LoopProblem lp = mg::MakeLoopProblem(cfg);
    rows.push_back(RunCase("loop" + std::to_string(n), lp.problem, lp.times, n <= lm_max, rel));
    PrintRow(rows.back());
  }
  // (keyframes, seconds) per method: 0 plain LM, then the inner solvers in kInner's order.
  std::vector<std::pair<double, double>> pts[5];
  for (const Row& r : rows) {
    for (int k = 0; k < 5; ++k) {
      const Reach& x = k == 0 ? r.lm : r.mgr[k - 1];
      if (x.seconds > 0) pts[k].emplace_back(r.n, x.seconds);
    }
  }
  if (!points.empty()) {
    if (std::FILE* f = std::fopen(points.c_str(), "a")) {
      for (int k = 0; k < 5; ++k)
        for (const auto& p : pts[k]) std::fprintf(f, "%.0f %d %.6g\n", p.first, k, p.second);
      std::fclose(f);
    }
    for (auto& v : pts) v.clear();
    if (std::FILE* f = std::fopen(points.c_str(), "r")) {
      double n = 0, t = 0;
      int k = 0;
      while (std::fscanf(f, "%lf %d %lf", &n, &k, &t) == 3) {
        if (k >= 0 && k < 5) pts[k].emplace_back(n, t);
      }
      std::fclose(f);
    }
    for (auto& v : pts) std::sort(v.begin(), v.end());
  }
  if (!svg.empty()) {
    mg::SvgPlot plot("keyframes", "time to optimum (1 + 1e-6) [s]");
    const char* names[5] = {"plain LM (BaSolver, dense Schur)", "MG-PCG (V-cycle preconditioner)",
                            "Jacobi-PCG (same system, no coarse levels)", "V-cycle (stationary)",
                            "sparse Cholesky of the same system"};
    for (int k = 0; k < 5; ++k) plot.AddSeries(names[k], pts[k]);
    if (!plot.Write(svg)) std::fprintf(stderr, "cannot write %s\n", svg.c_str());
  }
  return 0;
}
