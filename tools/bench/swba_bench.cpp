// swba_bench: the solver against Ceres 2.1 on identical synthetic EuRoC-like windows
// (and on the real KITTI problem in ../shared/data when present), in one run.
//
//   swba_bench [--reps R] [--write-gtsam DIR] [--data DIR] [--case NAME] [--swba-only]
//
// --case NAME runs only the cases whose name contains NAME (e.g. N10_M400, kitti);
// --swba-only skips Ceres (for profiling swba alone: perf record swba_bench --swba-only).
//
// Per case (Huber 1 or no loss, one thread):
//  - timed: 10 LM iterations, tolerances zero, R solves after a warm-up: median/min/max ms
//    of both, Ceres' own preprocessor / minimizer / total medians, the ratio against Ceres'
//    total and against its minimizer alone, both costs, allocations per solve;
//  - converged, once each, at Ceres' default tolerances and at a tight setting, both given
//    the same tolerances (mapped as described at `Tolerances`) and a cap neither should reach.
// Every run prints why each solver stopped and its accepted and rejected steps. Exit code 1
// when a converged run stopped at its cap (its costs then compare nothing).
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

// A stopping rule given to both solvers. Ceres' criteria and swba's (SolverOptions) differ in
// detail, so the mapping is close, not exact:
//   function_tolerance -> cost_tolerance: both stop on |cost change| <= tol * cost; Ceres
//     tests every candidate (also one it would reject) and returns without taking it, swba
//     tests accepted steps only and keeps the step.
//   gradient_tolerance -> gradient_tolerance: both max-norm, absolute; swba on the tangent
//     gradient, Ceres on x - Plus(x, -g) in the ambient (quaternion) coordinates.
//   parameter_tolerance -> step_tolerance: both |dx| <= tol (|x| + tol), tested before the
//     candidate cost; swba's dx is the tangent step and |x| omits the rotations, Ceres' are
//     ambient (each unit quaternion adds 1 to |x|^2).
struct Tolerances {
  const char* name;
  double function, gradient, parameter;
  int max_iterations;
  bool timed;  // run reps times with a warm-up, else once
};
constexpr Tolerances kTimed10{"10 it, tolerances zero", 0.0, 0.0, 0.0, 10, true};
constexpr Tolerances kCeresDefault{"ceres default tolerances", 1e-6, 1e-10, 1e-8, 2000, false};
constexpr Tolerances kTight{"tight tolerances", 1e-12, 1e-12, 1e-12, 2000, false};

struct Timing {
  double median = 0, min = 0, max = 0;
  double allocs = 0;
  double final_cost = 0;
  double initial_cost = 0;
  int iterations = 0;
  int accepted = 0, rejected = 0;
  bool capped = false;         // stopped by the iteration cap
  std::string termination;     // the solver's own name for why it stopped
  std::string message;         // Ceres' message (empty for swba)
  int raw_successful = -1;     // Ceres' summary.num_successful_steps as reported
  // Ceres' own summary, medians over the timed solves [ms]
  double pre_ms = 0, min_ms = 0, total_ms = 0;
};

#ifdef SWBA_HAVE_CERES
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
#endif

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
  Timing Run(double huber, const Tolerances& tol, int reps) {
    BaProblem p = prob.View();
    if (huber > 0) p.loss = RobustLoss{LossType::kHuber, huber};
    SolverOptions o;
    o.max_iterations = tol.max_iterations;
    o.cost_tolerance = tol.function;
    o.gradient_tolerance = tol.gradient;
    o.step_tolerance = tol.parameter;
    if (!tol.timed) reps = 1;
    std::vector<double> ms;
    std::uint64_t allocs = 0;
    SolverSummary s;
    for (int r = tol.timed ? -1 : 0; r < reps; ++r) {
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
    t.rejected = s.iterations - s.accepted;  // every linear solve is one accepted or rejected step
    t.capped = s.termination == Termination::kIterationCap;
    t.termination = TerminationName(s.termination);
    if (!s.status.ok()) t.message = s.status.ToText().c_str;
    return t;
  }
};

#ifdef SWBA_HAVE_CERES
Timing RunCeres(bench::CeresProblem& cp, const Tolerances& tol, int reps) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_SCHUR;
  o.num_threads = 1;
  o.max_num_iterations = tol.max_iterations;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.function_tolerance = tol.function;
  o.gradient_tolerance = tol.gradient;
  o.parameter_tolerance = tol.parameter;
  if (!tol.timed) reps = 1;
  std::vector<double> ms, pre, mini, total;
  std::uint64_t allocs = 0;
  ceres::Solver::Summary s;
  for (int r = tol.timed ? -1 : 0; r < reps; ++r) {
    cp.Reset();
    const auto a0 = alloc_guard::AllocationCount();
    const auto t0 = std::chrono::steady_clock::now();
    ceres::Solve(o, &cp.problem, &s);
    const auto t1 = std::chrono::steady_clock::now();
    const auto a1 = alloc_guard::AllocationCount();
    if (r >= 0) {
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      allocs += a1 - a0;
      pre.push_back(1e3 * s.preprocessor_time_in_seconds);
      mini.push_back(1e3 * s.minimizer_time_in_seconds);
      total.push_back(1e3 * s.total_time_in_seconds);
    }
  }
  Timing t = Summarise(ms, allocs, reps);
  t.final_cost = s.final_cost;
  t.initial_cost = s.initial_cost;
  t.iterations = static_cast<int>(s.iterations.size()) - 1;
  // num_successful_steps counts iteration 0 (the initial evaluation) as a successful step;
  // the accepted steps are the successful iterations after it.
  t.accepted = 0;
  for (std::size_t k = 1; k < s.iterations.size(); ++k) t.accepted += s.iterations[k].step_is_successful;
  t.rejected = s.num_unsuccessful_steps;
  t.raw_successful = s.num_successful_steps;
  // NO_CONVERGENCE is also Ceres' answer to its time limit, which is left at its default (1e9 s).
  t.capped = s.termination_type == ceres::NO_CONVERGENCE;
  t.termination = ceres::TerminationTypeToString(s.termination_type);
  t.message = s.message;
  t.pre_ms = Median(pre);
  t.min_ms = Median(mini);
  t.total_ms = Median(total);
  return t;
}
#endif

bool g_swba_only = false;
bool g_cap_hit = false;  // a converged run stopped at its cap: the comparison is not valid

void PrintStop(const char* who, const Timing& t) {
  char raw[64] = "";
  if (t.raw_successful >= 0) std::snprintf(raw, sizeof(raw), "; num_successful_steps %d", t.raw_successful);
  std::printf("    %s stop: %s after %d it (%d accepted, %d rejected%s)%s%s\n", who,
              t.termination.c_str(), t.iterations, t.accepted, t.rejected, raw,
              t.message.empty() ? "" : ": ", t.message.c_str());
}

void CompareConverged(SwbaRunner& sw, double huber, const Tolerances& tol
#ifdef SWBA_HAVE_CERES
                      , bench::CeresProblem& cp
#endif
) {
  std::printf("  %s (function %g, gradient %g, parameter %g; cap %d), one run each:\n", tol.name,
              tol.function, tol.gradient, tol.parameter, tol.max_iterations);
  const Timing sc = sw.Run(huber, tol, 1);
  std::printf("    swba  cost %.12g  %8.3f ms\n", sc.final_cost, sc.median);
  PrintStop("swba ", sc);
  bool capped = sc.capped;
#ifdef SWBA_HAVE_CERES
  if (!g_swba_only) {
    const Timing cc = RunCeres(cp, tol, 1);
    std::printf("    ceres cost %.12g  %8.3f ms (preprocessor %.3f, minimizer %.3f)\n", cc.final_cost,
                cc.median, cc.pre_ms, cc.min_ms);
    PrintStop("ceres", cc);
    capped = capped || cc.capped;
    const double rel = std::fabs(sc.final_cost - cc.final_cost) / std::fabs(cc.final_cost);
    std::printf("    relative cost difference %.2e (swba %s)\n", rel,
                sc.final_cost <= cc.final_cost ? "lower or equal" : "higher");
  }
#endif
  if (capped) {
    std::printf("    CAP HIT: a solver stopped at the iteration cap, this is not a converged result\n");
    g_cap_hit = true;
  }
}

void Compare(const char* name, synth::Problem& prob, double huber, int reps) {
  std::printf("\n== %s: %zu poses, %zu landmarks, %zu observations, loss %s\n", name,
              prob.poses.size(), prob.landmarks.size(), prob.observations.size(),
              huber > 0 ? "Huber 1" : "none");
#ifdef SWBA_HAVE_CERES
  bench::CeresProblem cp(prob, huber);  // from the initial state, before swba touches it
#endif
  SwbaRunner sw(prob);
  std::printf("  %s, %d timed solves each:\n", kTimed10.name, reps);
  const Timing s10 = sw.Run(huber, kTimed10, reps);
  std::printf("    swba  median %8.3f ms  min %8.3f  max %8.3f  cost %.10g -> %.10g  allocs/solve %.0f\n",
              s10.median, s10.min, s10.max, s10.initial_cost, s10.final_cost, s10.allocs);
  PrintStop("swba ", s10);
#ifdef SWBA_HAVE_CERES
  if (!g_swba_only) {
    const Timing c10 = RunCeres(cp, kTimed10, reps);
    std::printf("    ceres median %8.3f ms  min %8.3f  max %8.3f  cost %.10g -> %.10g  allocs/solve %.0f\n",
                c10.median, c10.min, c10.max, c10.initial_cost, c10.final_cost, c10.allocs);
    std::printf("    ceres summary medians: preprocessor %.3f ms  minimizer %.3f ms  total %.3f ms\n",
                c10.pre_ms, c10.min_ms, c10.total_ms);
    PrintStop("ceres", c10);
    const double r_total = c10.total_ms / s10.median, r_min = c10.min_ms / s10.median;
    std::printf("    ratio ceres/swba: %.1fx against Ceres' total, %.1fx against its minimizer only"
                " (swba/ceres %.3f, %.3f)\n",
                r_total, r_min, 1.0 / r_total, 1.0 / r_min);
    std::printf("{\"case\": \"%s\", \"huber\": %g, \"swba_ms_median\": %.4f, \"swba_ms_min\": %.4f, "
                "\"swba_ms_max\": %.4f, \"ceres_ms_median\": %.4f, \"ceres_preprocessor_ms\": %.4f, "
                "\"ceres_minimizer_ms\": %.4f, \"ceres_total_ms\": %.4f, \"ratio_total\": %.2f, "
                "\"ratio_minimizer\": %.2f, \"swba_cost_10\": %.10g, \"ceres_cost_10\": %.10g, "
                "\"swba_allocs\": %.0f, \"ceres_allocs\": %.0f}\n",
                name, huber, s10.median, s10.min, s10.max, c10.median, c10.pre_ms, c10.min_ms,
                c10.total_ms, r_total, r_min, s10.final_cost, c10.final_cost, s10.allocs, c10.allocs);
  }
#endif
  for (const Tolerances* tol : {&kCeresDefault, &kTight}) {
    CompareConverged(sw, huber, *tol
#ifdef SWBA_HAVE_CERES
                     , cp
#endif
    );
  }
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
    Compare(name, prob, 1.0, reps);
  }
  const std::string d = data_dir + "/gtsam_stereo_vo/";
  synth::Problem real;
  const auto rep = synth::ReadGtsam(d + "VO_calibration.txt", d + "VO_camera_poses_large.txt",
                                    d + "VO_stereo_factors_large.txt", &real);
  if (!rep.status.ok()) {
    std::printf("\nreal problem skipped: %s (%s)\n", rep.status.ToText().c_str, d.c_str());
  }
  for (double huber : {0.0, 1.0}) {
    if (!rep.status.ok()) break;
    const char* name = huber > 0 ? "kitti_gtsam_huber1" : "kitti_gtsam_noloss";
    if (!only_case.empty() && std::string(name).find(only_case) == std::string::npos) continue;
    synth::Problem copy = real;
    Compare(name, copy, huber, std::max(3, reps / 4));
  }
  if (g_cap_hit) {
    std::printf("\nswba_bench: a converged comparison stopped at its iteration cap (CAP HIT above)\n");
    return 1;
  }
  return 0;
}
