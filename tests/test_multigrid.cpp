// The multigrid error-state bundle adjustment (tools/multigrid, docs/multigrid.md): the
// analytic Jacobians through the interpolation against central differences, the coarse
// summary against the Schur complement of the measurements linearized in the control
// corrections, and the solver against BaSolver's optimum on small problems.
#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <vector>

#include "estimator_test_util.hpp"
#include "gtsam_io.hpp"
#include "interpolation.hpp"
#include "loop_problem.hpp"
#include "mg_solver.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using swba::test::SizedSolver;

namespace {

double LmOptimum(synth::Problem prob) {
  SizedSolver s(SizedSolver::For(prob));
  BaProblem p = prob.View();
  SolverOptions o;
  o.max_iterations = 60;
  o.cost_tolerance = 1e-14;
  o.gradient_tolerance = 1e-14;
  o.step_tolerance = 1e-14;
  return s.solver.Solve(&p, o).final_cost;
}

mg::MgStats RunMg(synth::Problem* prob, const std::vector<double>& times, mg::InnerSolver inner, int k,
                  int coarsest) {
  BaProblem p = prob->View();
  mg::MgOptions o;
  o.inner = inner;
  o.hierarchy.control_spacing = k;
  o.hierarchy.coarsest_nodes = coarsest;
  o.max_iterations = 60;
  mg::MgSolver s(p, times, o);
  return s.Solve(&p);
}

}  // namespace

TEST_CASE("interpolated corrections: analytic Jacobians match central differences") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, 1.0);
  const StereoPinhole cam = synth::Config::DefaultCamera();
  // Timestamps of three nodes between two controls; the middle one interpolates.
  std::vector<std::uint32_t> controls;
  std::vector<mg::InterpRow> rows;
  mg::BuildInterpolation({0.0, 0.35, 1.0, 1.6, 2.0}, 2, &controls, &rows);
  REQUIRE(controls == std::vector<std::uint32_t>{0, 2, 4});
  CHECK(rows[1].c0 == 0);
  CHECK(rows[1].c1 == 1);
  CHECK(rows[1].w1 == Approx(0.35));
  CHECK(rows[3].w1 == Approx(0.6));
  CHECK(rows[2].w0 == 1.0);
  CHECK(rows[2].w1 == 0.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vec6 xi0, xi1, n;
    for (int k = 0; k < 6; ++k) {
      xi0(k) = 0.1 * g(rng);
      xi1(k) = 0.1 * g(rng);
      n(k) = 0.2 * g(rng);
    }
    const SE3 T0 = SE3::Exp(n);
    const Vec3 X = T0.Inverse() * Vec3(0.5 * g(rng), 0.5 * g(rng), 4.0 + g(rng));
    const mg::InterpRow& row = rows[trial % 2 == 0 ? 1 : 3];
    const Vec3 z(300.0, 200.0, 290.0);
    Vec3 r;
    Mat36 J0, J1;
    REQUIRE(mg::InterpolatedResidual(cam, T0, row, xi0, xi1, X, z, 0.7, &r, &J0, &J1));
    Mat36 N0, N1;
    const double h = 1e-6;
    for (int k = 0; k < 6; ++k) {
      Vec3 rp, rm;
      Vec6 e = Vec6::Zero();
      e(k) = h;
      REQUIRE(mg::InterpolatedResidual(cam, T0, row, xi0 + e, xi1, X, z, 0.7, &rp));
      REQUIRE(mg::InterpolatedResidual(cam, T0, row, xi0 - e, xi1, X, z, 0.7, &rm));
      N0.col(k) = (rp - rm) / (2 * h);
      REQUIRE(mg::InterpolatedResidual(cam, T0, row, xi0, xi1 + e, X, z, 0.7, &rp));
      REQUIRE(mg::InterpolatedResidual(cam, T0, row, xi0, xi1 - e, X, z, 0.7, &rm));
      N1.col(k) = (rp - rm) / (2 * h);
    }
    CHECK((J0 - N0).norm() <= 1e-6 * (1.0 + N0.norm()));
    CHECK((J1 - N1).norm() <= 1e-6 * (1.0 + N1.norm()));
    // Without the J_l(delta) factor the Jacobian would be off by O(|delta|).
    Mat36 Jp;
    Vec3 uvu;
    REQUIRE(cam.ProjectWorld(SE3::Exp(mg::InterpolateCorrection(row, xi0, xi1)) * T0, X, &uvu, &Jp).ok());
    CHECK((row.w0 * Jp / 0.7 - N0).norm() > 1e3 * (J0 - N0).norm());
  }
}

TEST_CASE("coarse summary = Schur complement of the measurements in the control corrections") {
  mg::LoopConfig cfg;
  cfg.num_keyframes = 24;
  cfg.landmarks_per_m = 4.0;
  mg::LoopProblem lp = mg::MakeLoopProblem(cfg);
  BaProblem p = lp.problem.View();
  mg::MgOptions o;
  o.hierarchy.control_spacing = 3;
  o.hierarchy.coarsest_nodes = 2;
  mg::MgSolver s(p, lp.times, o);
  double cost = 0.0;
  REQUIRE(s.Linearize(p, &cost));
  REQUIRE(s.BuildSystem(p, 0.0));
  mg::Hierarchy& h = s.hierarchy();
  REQUIRE(h.num_levels() >= 2);
  REQUIRE(h.Build(true));
  const std::vector<mg::InterpRow>& rows = h.rows(0);
  const int nc = static_cast<int>(h.nodes(1)), m = static_cast<int>(p.num_landmarks);
  // Dense: J of every residual in [control corrections (chain rule through P), landmarks].
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6 * nc + 3 * m, 6 * nc + 3 * m);
  const Vec6 zero = Vec6::Zero();
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& ob = p.observations[a];
    const std::int32_t node = s.node_of_pose(ob.pose);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, 6 * nc + 3 * m);
    Vec3 r;
    Mat3 Jl;
    Vec3 uvu;
    REQUIRE(p.camera.ProjectWorld(p.poses[ob.pose], p.landmarks[ob.landmark], &uvu, nullptr, &Jl).ok());
    J.block<3, 3>(0, 6 * nc + 3 * static_cast<int>(ob.landmark)) = Jl / p.sigma_px;
    if (node >= 0) {
      const mg::InterpRow& row = rows[static_cast<std::size_t>(node)];
      Mat36 J0, J1;
      REQUIRE(mg::InterpolatedResidual(p.camera, p.poses[ob.pose], row, zero, zero, p.landmarks[ob.landmark],
                                       ob.z, p.sigma_px, &r, &J0, &J1));
      J.block<3, 6>(0, 6 * static_cast<int>(row.c0)) += J0;
      J.block<3, 6>(0, 6 * static_cast<int>(row.c1)) += J1;
    }
    H += J.transpose() * J;
  }
  const Eigen::MatrixXd Hll = H.bottomRightCorner(3 * m, 3 * m);
  const Eigen::MatrixXd Hcl = H.topRightCorner(6 * nc, 3 * m);
  const Eigen::MatrixXd Sc = H.topLeftCorner(6 * nc, 6 * nc) - Hcl * Hll.ldlt().solve(Hcl.transpose());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(6 * nc, 6 * nc);
  const mg::BlockCsr& C = h.matrix(1);
  for (std::uint32_t i = 0; i < C.n; ++i)
    for (std::uint32_t k = C.row_begin[i]; k < C.row_begin[i + 1]; ++k) A.block<6, 6>(6 * i, 6 * C.col[k]) = C.val[k];
  CHECK((A - Sc).norm() <= 1e-8 * Sc.norm());
}

TEST_CASE("multigrid LM reaches plain LM's optimum on a small loop problem") {
  mg::LoopConfig cfg;
  cfg.num_keyframes = static_cast<int>(test::Frames(100, 60, 40));
  mg::LoopProblem lp = mg::MakeLoopProblem(cfg);
  const double opt = LmOptimum(lp.problem);
  for (mg::InnerSolver inner : {mg::InnerSolver::kVCycle, mg::InnerSolver::kMultigridPcg}) {
    synth::Problem prob = lp.problem;
    const mg::MgStats st = RunMg(&prob, lp.times, inner, 4, 8);
    INFO(mg::InnerSolverName(inner) << ": " << st.initial_cost << " -> " << st.final_cost << ", LM " << opt);
    REQUIRE(st.trace.size() >= 2);
    CHECK(st.trace[1].cost < 0.5 * st.trace[0].cost);  // the first V-cycle step
    CHECK(std::fabs(st.final_cost - opt) <= 1e-6 * opt);
    // A V-cycle reduces the linear residual by a bounded factor per application.
    INFO("residual factor per inner iteration " << st.MeanFactor());
    CHECK(st.MeanFactor() < (inner == mg::InnerSolver::kVCycle ? 0.8 : 0.5));
  }
}

TEST_CASE("multigrid LM reaches plain LM's optimum on the GTSAM stereo VO problem") {
  const std::string d = std::string(SWBA_SHARED_DATA_DIR) + "/gtsam_stereo_vo/";
  synth::Problem real;
  const auto rep = synth::ReadGtsam(d + "VO_calibration.txt", d + "VO_camera_poses_large.txt",
                                    d + "VO_stereo_factors_large.txt", &real);
  if (rep.status.code() == StatusCode::kNotFound) {
    std::printf("SWBA-SKIP: %s not found\n", d.c_str());
    return;
  }
  REQUIRE_OK(rep.status);
  std::vector<double> times;
  for (std::size_t i = 0; i < real.poses.size(); ++i) times.push_back(static_cast<double>(i));
  const double opt = LmOptimum(real);
  const mg::MgStats st = RunMg(&real, times, mg::InnerSolver::kMultigridPcg, 4, 4);
  CHECK(std::fabs(st.final_cost - opt) <= 1e-6 * opt);
}
