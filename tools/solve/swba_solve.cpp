// swba_solve: solves a stereo BA problem in the GTSAM VO text format as one batch, with
// the estimator's own solver, and prints one JSON object as its last line.
//
//   swba_solve --calibration F --poses F --factors F   (or --prefix P for P_calibration.txt,
//              P_camera_poses.txt, P_stereo_factors.txt)
//              [--huber DELTA] [--iters K] [--tol zero] [--reps R] [--write-solution FILE]
// Tolerances: cost and step 1e-12, gradient 1e-10, far tighter than Ceres' defaults (1e-6,
// 1e-8, 1e-10), so its iteration counts compare only with a Ceres run at the same tolerances
// (swba_bench prints both). --iters defaults to 1000, a cap the tolerances end first: the
// real problem with Huber 1 ends by the cost tolerance after 721 iterations (Ceres at 1e-12:
// 720; at Ceres' defaults both take 28-29).
// Exit codes: 0 ok, 2 malformed input or bad arguments, 1 solver failure.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "common/alloc_guard.hpp"
#include "estimator/ba/solver.hpp"
#include "gtsam_io.hpp"

using namespace swba;

namespace {
int Usage(const char* msg) {
  std::fprintf(stderr,
               "swba_solve: %s\nusage: swba_solve (--prefix P | --calibration F --poses F --factors F)\n"
               "       [--huber DELTA] [--iters K] [--tol zero] [--reps R] [--write-solution FILE]\n",
               msg);
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  std::string calib, poses, factors, solution, name;
  double huber = 0.0;
  int iters = 1000, reps = 1;
  bool tol_zero = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "swba_solve: %s needs a value\n", what);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--calibration") calib = next("--calibration");
    else if (a == "--poses") poses = next("--poses");
    else if (a == "--factors") factors = next("--factors");
    else if (a == "--prefix") {
      const std::string p = next("--prefix");
      calib = p + "_calibration.txt";
      poses = p + "_camera_poses.txt";
      factors = p + "_stereo_factors.txt";
    } else if (a == "--huber") huber = std::atof(next("--huber"));
    else if (a == "--iters") iters = std::atoi(next("--iters"));
    else if (a == "--reps") reps = std::atoi(next("--reps"));
    else if (a == "--tol") tol_zero = std::string(next("--tol")) == "zero";
    else if (a == "--write-solution") solution = next("--write-solution");
    else return Usage(("unknown argument " + a).c_str());
  }
  if (calib.empty() || poses.empty() || factors.empty()) return Usage("missing input files");
  if (iters < 1 || reps < 1 || huber < 0.0) return Usage("--iters and --reps must be >= 1, --huber >= 0");
  name = factors.substr(factors.find_last_of('/') + 1);

  synth::Problem prob;
  const synth::GtsamReadReport rep = synth::ReadGtsam(calib, poses, factors, &prob);
  if (!rep.status.ok()) {
    std::fprintf(stderr, "swba_solve: %s file: %s\n", rep.file, rep.status.ToText().c_str);
    return 2;
  }
  std::printf("read %zu poses, %zu landmarks, %zu observations; skipped %u factor lines with "
              "non-finite numbers; %u rotations projected onto SO(3) (largest change %.2e)\n",
              prob.poses.size(), prob.landmarks.size(), prob.observations.size(), rep.skipped,
              rep.rotations_projected, rep.max_rotation_fix);

  // All memory, once: sized from the problem.
  SolverCapacity cap;
  cap.max_poses = static_cast<std::uint32_t>(prob.poses.size());
  cap.max_landmarks = static_cast<std::uint32_t>(prob.landmarks.size());
  cap.max_observations = static_cast<std::uint32_t>(prob.observations.size());
  cap.max_relative = 0;
  std::vector<unsigned char> memory(BaSolver::BytesNeeded(cap));
  Arena arena(memory.data(), memory.size());
  BaSolver solver;
  const Status st = solver.Init(cap, &arena);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_solve: %s\n", st.ToText().c_str);
    return 1;
  }
  const std::vector<SE3> poses0 = prob.poses;
  const std::vector<Vec3> landmarks0 = prob.landmarks;
  BaProblem p = prob.View();
  if (huber > 0.0) p.loss = RobustLoss{LossType::kHuber, huber};
  SolverOptions o;
  o.max_iterations = iters;
  if (tol_zero) {
    o.gradient_tolerance = o.step_tolerance = o.cost_tolerance = 0.0;
  } else {
    o.gradient_tolerance = 1e-10;
    o.step_tolerance = 1e-12;
    o.cost_tolerance = 1e-12;
  }

  std::vector<double> ms;
  std::uint64_t allocs = 0;
  SolverSummary sum;
  for (int r = -1; r < reps; ++r) {  // r = -1: warm-up
    std::copy(poses0.begin(), poses0.end(), prob.poses.begin());
    std::copy(landmarks0.begin(), landmarks0.end(), prob.landmarks.begin());
    const std::uint64_t a0 = alloc_guard::AllocationCount();
    const auto t0 = std::chrono::steady_clock::now();
    sum = solver.Solve(&p, o);
    const auto t1 = std::chrono::steady_clock::now();
    const std::uint64_t a1 = alloc_guard::AllocationCount();
    if (r >= 0) {
      ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      allocs += a1 - a0;
    }
  }
  if (!sum.status.ok()) {
    std::fprintf(stderr, "swba_solve: %s\n", sum.status.ToText().c_str);
    return 1;
  }
  if (!solution.empty() && !synth::WriteGtsamPoses(prob, rep.pose_ids, solution)) {
    std::fprintf(stderr, "swba_solve: cannot write %s\n", solution.c_str());
    return 1;
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  std::printf(
      "{\"problem\": \"%s\", \"poses\": %zu, \"landmarks\": %zu, \"observations\": %zu, "
      "\"skipped\": %u, \"iterations\": %d, \"initial_cost\": %.12g, \"final_cost\": %.12g, "
      "\"solve_ms_median\": %.4f, \"solve_ms_min\": %.4f, \"solve_ms_max\": %.4f, "
      "\"allocs_per_solve\": %.1f, \"termination\": \"%s\"}\n",
      name.c_str(), prob.poses.size(), prob.landmarks.size(), prob.observations.size(), rep.skipped,
      sum.iterations, sum.initial_cost, sum.final_cost, sorted[sorted.size() / 2], sorted.front(),
      sorted.back(), static_cast<double>(allocs) / reps, TerminationName(sum.termination));
  return 0;
}
