// swba_bench: the solver against Ceres 2.1 on identical synthetic EuRoC-like windows
// (and on the real KITTI problem in ../shared/data when present), in one run.
//
//   swba_bench [--reps R] [--write-gtsam DIR] [--data DIR] [--case NAME] [--swba-only]
//
// --case NAME runs only the cases whose name contains NAME (e.g. N10_M400, kitti);
// --swba-only skips Ceres (for profiling swba alone: perf record swba_bench --swba-only).
//
// Per case: median/min/max ms of both solvers (10 LM iterations, tolerances zero, Huber 1,
// one thread), the ratio, both final costs, allocations per solve of both; then both run to
// convergence and their final costs are compared.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/alloc_guard.hpp"
#include "estimator/ba/solver.hpp"
#include "gtsam_io.hpp"
#include "synthetic_ba.hpp"
#ifdef SWBA_HAVE_CERES
#include "ceres_ba.hpp"
#endif

using namespace swba;

namespace {

struct Timing {
  double median = 0, min = 0, max = 0;
  double allocs = 0;
  double final_cost = 0;
  double initial_cost = 0;
  int iterations = 0;
  int accepted = -1;  // swba only
};

Timing Summarise(std::vector<double> ms, std::uint64_t allocs, int reps) {
  std::sort(ms.begin(), ms.end());
  Timing t;
  t.median = ms[ms.size() / 2];
  t.min = ms.front();
  t.max = ms.back();
  t.allocs = static_cast<double>(allocs) / reps;
  return t;
}

struct SwbaRunner {
  synth::Problem& prob;
  std::vector<unsigned char> memory;
  Arena arena;
  BaSolver solver;
  std::vector<SE3> poses0;
  std::vector<Vec3> landmarks0;

  explicit SwbaRunner(synth::Problem& p) : prob(p), poses0(p.poses), landmarks0(p.landmarks) {
    SolverCapacity cap;
    cap.max_poses = static_cast<std::uint32_t>(p.poses.size());
    cap.max_landmarks = static_cast<std::uint32_t>(p.landmarks.size());
    cap.max_observations = static_cast<std::uint32_t>(p.observations.size());
    memory.resize(BaSolver::BytesNeeded(cap));
    arena = Arena(memory.data(), memory.size());
    if (!solver.Init(cap, &arena).ok()) std::abort();
  }
  void Reset() {
    std::copy(poses0.begin(), poses0.end(), prob.poses.begin());
    std::copy(landmarks0.begin(), landmarks0.end(), prob.landmarks.begin());
  }
  Timing Run(double huber, int iters, bool tol_zero, int reps) {
    BaProblem p = prob.View();
    if (huber > 0) p.loss = RobustLoss{LossType::kHuber, huber};
    SolverOptions o;
    o.max_iterations = iters;
    if (tol_zero) {
      o.gradient_tolerance = o.step_tolerance = o.cost_tolerance = 0.0;
    } else {  // run to convergence
      o.step_tolerance = 1e-12;
      o.cost_tolerance = 1e-12;
    }
    std::vector<double> ms;
    std::uint64_t allocs = 0;
    SolverSummary s;
    for (int r = -1; r < reps; ++r) {
      Reset();
      const auto a0 = alloc_guard::AllocationCount();
      const auto t0 = std::chrono::steady_clock::now();
      s = solver.Solve(&p, o);
      const auto t1 = std::chrono::steady_clock::now();
      const auto a1 = alloc_guard::AllocationCount();
      if (r >= 0) {
        ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
        allocs += a1 - a0;
      }
    }
    Timing t = Summarise(ms, allocs, reps);
    t.final_cost = s.final_cost;
    t.initial_cost = s.initial_cost;
    t.iterations = s.iterations;
    t.accepted = s.accepted;
    return t;
  }
};

#ifdef SWBA_HAVE_CERES
Timing RunCeres(bench::CeresProblem& cp, int iters, bool tol_zero, int reps) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_SCHUR;
  o.num_threads = 1;
  o.max_num_iterations = iters;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  if (tol_zero) {
    o.function_tolerance = o.gradient_tolerance = o.parameter_tolerance = 0.0;
  } else {
    o.function_tolerance = 1e-12;
    o.parameter_tolerance = 1e-12;
  }
  std::vector<double> ms;
  std::uint64_t allocs = 0;
  ceres::Solver::Summary s;
  for (int r = -1; r < reps; ++r) {
    cp.Reset();
    const auto a0 = alloc_guard::AllocationCount();
    const auto t0 = std::chrono::steady_clock::now();
    ceres::Solve(o, &cp.problem, &s);
    const auto t1 = std::chrono::steady_clock::now();
    const auto a1 = alloc_guard::AllocationCount();
    if (r >= 0) {
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      allocs += a1 - a0;
    }
  }
  Timing t = Summarise(ms, allocs, reps);
  t.final_cost = s.final_cost;
  t.initial_cost = s.initial_cost;
  t.iterations = static_cast<int>(s.iterations.size()) - 1;
  return t;
}
#endif

bool g_swba_only = false;

void Compare(const char* name, synth::Problem& prob, double huber, int reps, int conv_iters) {
  std::printf("\n== %s: %zu poses, %zu landmarks, %zu observations, loss %s\n", name,
              prob.poses.size(), prob.landmarks.size(), prob.observations.size(),
              huber > 0 ? "Huber 1" : "none");
#ifdef SWBA_HAVE_CERES
  bench::CeresProblem cp(prob, huber);  // from the initial state, before swba touches it
#endif
  SwbaRunner sw(prob);
  const Timing s10 = sw.Run(huber, 10, true, reps);
  std::printf("  swba   10 it: median %8.3f ms  min %8.3f  max %8.3f  cost %.10g -> %.10g  allocs/solve %.0f"
              "  (%d accepted)\n",
              s10.median, s10.min, s10.max, s10.initial_cost, s10.final_cost, s10.allocs, s10.accepted);
  const Timing sc = sw.Run(huber, conv_iters, false, 1);
  if (g_swba_only) {
    std::printf("  converged: swba %.12g (%d it)\n", sc.final_cost, sc.iterations);
    return;
  }
#ifdef SWBA_HAVE_CERES
  const Timing c10 = RunCeres(cp, 10, true, reps);
  std::printf("  ceres  10 it: median %8.3f ms  min %8.3f  max %8.3f  cost %.10g -> %.10g  allocs/solve %.0f\n",
              c10.median, c10.min, c10.max, c10.initial_cost, c10.final_cost, c10.allocs);
  const double ratio = c10.median / s10.median;
  std::printf("  speed-up (ceres / swba, median): %.1fx   per iteration: swba %.4f ms, ceres %.4f ms\n",
              ratio, s10.median / 10.0, c10.median / 10.0);
  const Timing cc = RunCeres(cp, conv_iters, false, 1);
  const double rel = std::fabs(sc.final_cost - cc.final_cost) / std::fabs(cc.final_cost);
  std::printf("  converged: swba %.12g (%d it)  ceres %.12g (%d it)  relative difference %.2e %s\n",
              sc.final_cost, sc.iterations, cc.final_cost, cc.iterations, rel,
              rel <= 1e-6 ? "(<= 1e-6: same optimum)" : "(> 1e-6: DIFFERENT)");
  std::printf("{\"case\": \"%s\", \"huber\": %g, \"swba_ms_median\": %.4f, \"swba_ms_min\": %.4f, "
              "\"swba_ms_max\": %.4f, \"ceres_ms_median\": %.4f, \"ceres_ms_min\": %.4f, "
              "\"ceres_ms_max\": %.4f, \"ratio\": %.2f, \"swba_cost_10\": %.10g, \"ceres_cost_10\": %.10g, "
              "\"swba_cost_converged\": %.12g, \"ceres_cost_converged\": %.12g, \"swba_allocs\": %.0f, "
              "\"ceres_allocs\": %.0f}\n",
              name, huber, s10.median, s10.min, s10.max, c10.median, c10.min, c10.max, ratio,
              s10.final_cost, c10.final_cost, sc.final_cost, cc.final_cost, s10.allocs, c10.allocs);
#else
  std::printf("  converged: swba %.12g (%d it); Ceres not built in (install libceres-dev)\n",
              sc.final_cost, sc.iterations);
#endif
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 20;
  std::string write_dir, data_dir = std::string(SWBA_SHARED_DATA_DIR), only_case;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--reps" && i + 1 < argc) reps = std::atoi(argv[++i]);
    else if (a == "--write-gtsam" && i + 1 < argc) write_dir = argv[++i];
    else if (a == "--data" && i + 1 < argc) data_dir = argv[++i];
    else if (a == "--case" && i + 1 < argc) only_case = argv[++i];
    else if (a == "--swba-only") g_swba_only = true;
    else {
      std::fprintf(stderr, "usage: swba_bench [--reps R] [--write-gtsam DIR] [--data DIR] "
                           "[--case NAME] [--swba-only]\n");
      return 2;
    }
  }
  std::printf("swba_bench: synthetic EuRoC-like windows (fx=fy=458, cx=367, cy=248, b=0.11 m, "
              "752x480, 0.2 m spacing, landmarks 2-15 m, tracks 3-10, 0.5 px noise, 5%% outliers "
              "of 10-40 px), %d timed solves after one warm-up, 1 thread\n", reps);
#ifndef SWBA_HAVE_CERES
  std::printf("swba_bench: Ceres not found at build time: swba timings only\n");
#endif
  const int cases[4][2] = {{5, 200}, {10, 400}, {20, 800}, {30, 1500}};
  for (const auto& c : cases) {
    synth::Config cfg;
    cfg.num_poses = c[0];
    cfg.num_landmarks = c[1];
    cfg.seed = static_cast<std::uint64_t>(1000 + c[0]);
    synth::Problem prob = synth::Make(cfg);
    char name[64];
    std::snprintf(name, sizeof(name), "N%d_M%d", c[0], c[1]);
    if (!only_case.empty() && std::string(name).find(only_case) == std::string::npos) continue;
    if (!write_dir.empty()) synth::WriteGtsam(prob, write_dir + "/" + name);
    Compare(name, prob, 1.0, reps, 100);
  }
  const std::string d = data_dir + "/gtsam_stereo_vo/";
  synth::Problem real;
  const auto rep = synth::ReadGtsam(d + "VO_calibration.txt", d + "VO_camera_poses_large.txt",
                                    d + "VO_stereo_factors_large.txt", &real);
  if (!rep.status.ok()) {
    std::printf("\nreal problem skipped: %s (%s)\n", rep.status.ToText().c_str, d.c_str());
    return 0;
  }
  for (double huber : {0.0, 1.0}) {
    const char* name = huber > 0 ? "kitti_gtsam_huber1" : "kitti_gtsam_noloss";
    if (!only_case.empty() && std::string(name).find(only_case) == std::string::npos) continue;
    synth::Problem copy = real;
    Compare(name, copy, huber, std::max(3, reps / 4), 200);
  }
  return 0;
}
