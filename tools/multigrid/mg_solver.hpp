// Levenberg-Marquardt bundle adjustment whose linear step is solved on the multigrid
// hierarchy of error-state corrections (mg_levels.hpp, docs/multigrid.md). Host benchmark
// code: std::vector, no arena. Reprojection factors only (no relative-pose factors, no
// prior, squared loss), as the problems of the multigrid benchmark.
//
// Per iteration: linearize every observation (analytic Jacobians, factors.hpp conventions);
// eliminate each landmark's damped 3x3 block into the sparse fine reduced camera system;
// restrict it down the levels (Galerkin summaries on the controls); solve the damped step
// with the chosen inner solver to the forcing tolerance; back-substitute the landmarks;
// accept or reject by the gain ratio with the same damping update as BaSolver.
#pragma once

#include <cstdint>
#include <vector>

#include "estimator/ba/problem.hpp"
#include "mg_levels.hpp"

namespace swba::mg {

struct MgOptions {
  HierarchyOptions hierarchy;
  InnerSolver inner = InnerSolver::kMultigridPcg;
  double forcing = 1e-2;         // inner stop: |b - S dx| <= forcing |b|
  int max_inner = 300;           // inner iterations per step
  int max_iterations = 50;       // linear solves (accepted + rejected)
  double cost_tolerance = 1e-12; // stop when |dcost| <= tol cost
  double initial_radius = 1e4;   // as SolverOptions
  double min_relative_decrease = 1e-3;
  double min_diagonal = 1e-6;
  double max_diagonal = 1e32;
  double target_cost = 0.0;      // > 0: stop as soon as the cost is at or below it
};

struct MgTracePoint {
  double seconds = 0.0;  // since the start of Solve
  double cost = 0.0;
  int iterations = 0;    // linear solves so far
  int inner = 0;         // inner iterations so far
};

struct MgStats {
  int iterations = 0, accepted = 0, inner = 0;
  double initial_cost = 0.0, final_cost = 0.0;
  // Wall time [s] of the phases: linearization, landmark elimination into the fine system,
  // the summaries (restriction down the levels, diagonal and coarsest factorizations), the
  // inner solve, back-substitution and candidate cost.
  double t_linearize = 0.0, t_schur = 0.0, t_summary = 0.0, t_inner = 0.0, t_candidate = 0.0;
  double log_factor_sum = 0.0;  // sum over steps of log(residual ratio) / inner iterations
  int factor_steps = 0;
  std::vector<MgTracePoint> trace;  // the initial state and every accepted step
  // Geometric mean over the steps of the residual reduction per inner iteration.
  double MeanFactor() const;
};

class MgSolver {
 public:
  // `times`: one timestamp per problem pose [s], strictly increasing. Builds the patterns.
  MgSolver(const BaProblem& p, const std::vector<double>& times, const MgOptions& o);
  MgStats Solve(BaProblem* p);

  // Cost 0.5 sum |r|^2 of (poses, landmarks); false if a point is behind a camera.
  bool Cost(const BaProblem& p, const SE3* poses, const Vec3* landmarks, double* cost) const;
  // For tests: linearize at the current state and build the hierarchy for damping mu.
  bool Linearize(const BaProblem& p, double* cost);
  bool BuildSystem(const BaProblem& p, double mu);
  Hierarchy& hierarchy() { return h_; }
  const std::vector<double>& rhs() const { return rhs_; }
  std::int32_t node_of_pose(std::uint32_t i) const { return node_[i]; }

 private:
  double ModelDecrease(const BaProblem& p) const;
  void BackSubstitute(const BaProblem& p);

  MgOptions opt_;
  Hierarchy h_;
  std::vector<std::int32_t> node_;      // per pose: node (free pose index) or -1
  std::vector<std::uint32_t> pair_off_;  // per landmark: offset into pair_slot_ (t^2 each)
  std::vector<std::uint32_t> pair_slot_;
  // Linearization, per observation: whitened residual and Jacobians; per pose / landmark.
  std::vector<Vec3> r_;
  std::vector<Mat36> Jp_;
  std::vector<Mat3> Jl_;
  std::vector<std::uint8_t> used_;
  std::vector<Mat6> U_;
  std::vector<Vec6> gp_;
  std::vector<Mat3> V_, Vinv_;
  std::vector<Vec3> gl_;
  std::vector<double> rhs_, dx_;
  std::vector<Vec3> dl_;
  std::vector<SE3> cand_poses_;
  std::vector<Vec3> cand_landmarks_;
};

}  // namespace swba::mg
