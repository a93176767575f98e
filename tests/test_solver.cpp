// The Schur-complement LM solver: its step equals a dense solve of the full normal
// equations, it converges on synthetic problems, honours its deadline, refuses bad
// problems without touching the state, and never allocates.
#include <limits>
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

#include "estimator/ba/dense_cholesky.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator_test_util.hpp"
#include "test_support.hpp"

using namespace swba;
using swba::test::SizedSolver;

namespace {

// A synthetic problem of the given size; the generator's defaults otherwise (0.5 px noise,
// 5% outliers, perturbed initial poses).
synth::Problem SmallProblem(int num_poses, int num_landmarks, std::uint64_t seed = 1) {
  synth::Config cfg;
  cfg.num_poses = num_poses;
  cfg.num_landmarks = num_landmarks;
  cfg.seed = seed;
  return synth::Make(cfg);
}

// Dense reference: J (whitened, IRLS-weighted) of every residual w.r.t. [free poses, landmarks]
// built from the camera model's own Jacobians, then (J^T J + H_prior + mu D) x = -(J^T r + g_prior).
struct DenseStep {
  Eigen::VectorXd x;
  std::vector<int> block;
};

DenseStep DenseReference(const BaProblem& p, double mu, const std::vector<double>& H_prior_dense,
                         const std::vector<double>& b_prior_dense) {
  std::vector<int> block(p.num_poses, -1);
  int nb = 0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i)
    if (!p.pose_fixed[i]) block[i] = nb++;
  const int np = 6 * nb, n = np + 3 * static_cast<int>(p.num_landmarks);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(n);
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& o = p.observations[a];
    if (!o.active) continue;
    Vec3 uvu;
    Mat36 Jp;
    Mat3 Jx;
    REQUIRE(p.camera.ProjectWorld(p.poses[o.pose], p.landmarks[o.landmark], &uvu, &Jp, &Jx).ok());
    Vec3 r = (uvu - o.z) / p.sigma_px;
    const int rows = o.stereo ? 3 : 2;
    if (!o.stereo) r(2) = 0.0;
    double w = 1.0;
    p.loss.Evaluate(r.squaredNorm(), &w);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, n);
    if (block[o.pose] >= 0) J.block(0, 6 * block[o.pose], 3, 6) = Jp / p.sigma_px;
    J.block(0, np + 3 * static_cast<int>(o.landmark), 3, 3) = Jx / p.sigma_px;
    J *= std::sqrt(w);
    r *= std::sqrt(w);
    J.bottomRows(3 - rows).setZero();
    H += J.transpose() * J;
    g += J.transpose() * r;
  }
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    Mat6 Ja, Jb;
    const Vec6 r = f.Evaluate(p.poses[f.a], p.poses[f.b], &Ja, &Jb);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, n);
    if (block[f.a] >= 0) J.block(0, 6 * block[f.a], 6, 6) = Ja;
    if (block[f.b] >= 0) J.block(0, 6 * block[f.b], 6, 6) = Jb;
    H += J.transpose() * J;
    g += J.transpose() * r;
  }
  if (p.prior.num_poses > 0) {
    const int m = 6 * static_cast<int>(p.prior.num_poses);
    Eigen::Map<const Eigen::MatrixXd> Hp(H_prior_dense.data(), m, m);
    Eigen::Map<const Eigen::VectorXd> bp(b_prior_dense.data(), m);
    for (std::uint32_t k = 0; k < p.prior.num_poses; ++k) {
      const int bk = block[p.prior.pose_index[k]];
      if (bk < 0) continue;
      // dx_k = Log(T_k T0_k^-1) moves by Jl^-1(dx_k) d under T <- Exp(d) T.
      auto delta = [&](std::uint32_t i) {
        return (p.poses[p.prior.pose_index[i]] * p.prior.linearization_point[i].Inverse()).Log();
      };
      const Mat6 Jk = SE3::LeftJacobianInverse(delta(k));
      Vec6 grad = bp.segment<6>(6 * k);
      for (std::uint32_t l = 0; l < p.prior.num_poses; ++l) {
        grad += Hp.block<6, 6>(6 * k, 6 * l) * delta(l);
        const int bl = block[p.prior.pose_index[l]];
        if (bl >= 0) {
          H.block<6, 6>(6 * bk, 6 * bl) += Jk.transpose() * Hp.block<6, 6>(6 * k, 6 * l) * SE3::LeftJacobianInverse(delta(l));
        }
      }
      g.segment<6>(6 * bk) += Jk.transpose() * grad;
    }
  }
  if (p.point_prior != nullptr) {
    // Camera-frame point priors: p_c = T X, dp_c/d(pose) = [I, -hat(p_c)], dp_c/dX = R.
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
      const CameraPointPrior& cp = p.point_prior[j];
      if (!cp.active) continue;
      const SE3& T = p.poses[cp.pose];
      const Vec3 p_c = T * p.landmarks[j];
      Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, n);
      if (block[cp.pose] >= 0) {
        J.block<3, 3>(0, 6 * block[cp.pose]) = Mat3::Identity();
        J.block<3, 3>(0, 6 * block[cp.pose] + 3) = -Hat(p_c);
      }
      J.block<3, 3>(0, np + 3 * static_cast<int>(j)) = T.rotation().Matrix();
      H += J.transpose() * cp.H * J;
      g += J.transpose() * cp.Gradient(p_c);
    }
  }
  Eigen::MatrixXd A = H;
  for (int d = 0; d < n; ++d) A(d, d) += mu * std::min(std::max(H(d, d), 1e-6), 1e32);
  DenseStep out;
  out.x = A.ldlt().solve(-g);
  out.block = block;
  return out;
}

void CheckStepMatchesDense(synth::Problem& sp, const std::vector<double>& Hp,
                           const std::vector<double>& bp, const PosePriorView& prior, double mu,
                           const CameraPointPrior* point_prior = nullptr) {
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.prior = prior;
  p.point_prior = point_prior;
  p.loss = RobustLoss{LossType::kHuber, 2.0};
  REQUIRE(s.solver.ComputeStep(&p, mu));
  const DenseStep ref = DenseReference(p, mu, Hp, bp);
  int free_poses = 0;
  for (int b : ref.block) free_poses += b >= 0;
  const int np = 6 * free_poses;
  Eigen::VectorXd x(ref.x.size());
  for (std::uint32_t i = 0; i < p.num_poses; ++i)
    if (ref.block[i] >= 0) x.segment<6>(6 * ref.block[i]) = s.solver.pose_step(i);
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) x.segment<3>(np + 3 * static_cast<int>(j)) = s.solver.landmark_step(j);
  const double rel = (x - ref.x).norm() / ref.x.norm();
  INFO("relative difference " << rel << ", |x| = " << ref.x.norm());
  CHECK(rel < 1e-9);
}

}  // namespace

TEST_CASE("Schur step equals the dense solve of the full normal equations") {
  synth::Problem sp = SmallProblem(5, 40, 7);
  // Some mono observations and a motion-model factor, so every path is exercised.
  for (std::size_t a = 0; a < sp.observations.size(); a += 7) sp.observations[a].stereo = false;
  RelativePoseFactor f;
  f.a = 1;
  f.b = 2;
  f.T_ab = sp.poses_gt[1] * sp.poses_gt[2].Inverse();
  f.sqrt_info = SqrtInfoFromSigmas(0.05, 0.01);
  sp.relative.push_back(f);
  for (double mu : {1e-8, 1e-4, 1.0}) {
    INFO("mu = " << mu);
    CheckStepMatchesDense(sp, {}, {}, PosePriorView{}, mu);
  }
}

TEST_CASE("Schur step equals the dense solve with duplicate, unordered and gapped observations") {
  // The reduced system is built per landmark over the span of pose blocks that see it
  // (reduced_system.cpp): a pose seeing a point twice sums its W blocks, a pose in the middle of the
  // span that does not see it splits the span into runs, and the within-landmark order of
  // the observations must not matter. Also: poses with an observation count that is not a
  // multiple of the 4 SIMD lanes, and a landmark seen only by the fixed pose.
  synth::Problem sp = SmallProblem(6, 30, 23);
  std::vector<std::vector<BaObservation>> per(sp.landmarks.size());
  for (std::size_t j = 0; j < sp.landmarks.size(); ++j)
    for (std::uint32_t a = sp.landmark_begin[j]; a < sp.landmark_begin[j + 1]; ++a)
      per[j].push_back(sp.observations[a]);
  int duplicated = 0, gapped = 0, reversed = 0;
  for (std::size_t j = 0; j < per.size(); ++j) {
    std::vector<BaObservation>& obs = per[j];
    if (j % 5 == 0) {  // a second, slightly different observation from the same pose
      BaObservation twin = obs[obs.size() / 2];
      twin.z += Vec3(0.7, -0.4, 0.5);
      obs.insert(obs.begin() + static_cast<long>(obs.size() / 2) + 1, twin);
      ++duplicated;
    } else if (j % 5 == 1 && obs.size() >= 4) {  // drop an inner pose: a gap in the span
      obs.erase(obs.end() - 2);
      ++gapped;
    } else if (j % 5 == 2) {  // observations not sorted by pose
      std::reverse(obs.begin(), obs.end());
      ++reversed;
    } else if (j % 5 == 3) {  // mono
      obs.back().stereo = false;
    }
  }
  // Landmark 4: seen only by the fixed pose 0.
  if (per[4].size() > 0) {
    BaObservation only = per[4].front();
    per[4].assign(1, only);
    per[4][0].pose = 0;
  }
  sp.observations.clear();
  sp.landmark_begin.clear();
  for (std::size_t j = 0; j < per.size(); ++j) {
    sp.landmark_begin.push_back(static_cast<std::uint32_t>(sp.observations.size()));
    for (BaObservation o : per[j]) {
      o.landmark = static_cast<std::uint32_t>(j);
      sp.observations.push_back(o);
    }
  }
  sp.landmark_begin.push_back(static_cast<std::uint32_t>(sp.observations.size()));
  INFO(duplicated << " duplicated, " << gapped << " gapped, " << reversed << " reversed landmarks");
  REQUIRE(duplicated > 0);
  REQUIRE(gapped > 0);
  REQUIRE(reversed > 0);
  for (double mu : {1e-8, 1e-3, 1.0}) {
    INFO("mu = " << mu);
    CheckStepMatchesDense(sp, {}, {}, PosePriorView{}, mu);
  }
}

TEST_CASE("Schur step equals the dense solve when many landmarks share one span (grouped updates)") {
  // With tracks as long as the window every landmark is seen by every pose: after sorting
  // by span they form groups of kGroup (and a remainder) whose Schur terms are added by one
  // rank-3g update each. Half the landmarks then lose one pose, which makes them shorter
  // spans, gapped spans or spans of one block.
  synth::Config cfg;
  cfg.num_poses = 5;
  cfg.num_landmarks = 27;
  cfg.min_track = 5;
  cfg.max_track = 5;
  cfg.seed = 31;
  synth::Problem sp = synth::Make(cfg);
  int full = 0;  // landmarks seen by all five poses (the generator drops out-of-image ones)
  for (std::size_t j = 0; j < sp.landmarks.size(); ++j) full += sp.landmark_begin[j + 1] - sp.landmark_begin[j] == 5u;
  INFO(full << " landmarks seen by every pose");
  REQUIRE(full >= 9);  // more than two groups of 4
  for (double mu : {1e-8, 1e-3}) {
    INFO("all spans equal, mu = " << mu);
    CheckStepMatchesDense(sp, {}, {}, PosePriorView{}, mu);
  }
  for (std::size_t j = 0; j < sp.landmarks.size(); j += 2) {
    const std::uint32_t k = sp.landmark_begin[j + 1] - sp.landmark_begin[j];
    sp.observations[sp.landmark_begin[j] + static_cast<std::uint32_t>(j) % k].active = false;
  }
  for (double mu : {1e-8, 1e-3}) {
    INFO("mixed spans, mu = " << mu);
    CheckStepMatchesDense(sp, {}, {}, PosePriorView{}, mu);
  }
}

TEST_CASE("The reduced system's Cholesky matches Eigen's and refuses what is not positive definite") {
  for (int n : {1, 5, 6, 17, 54, 61}) {
    INFO("n = " << n);
    Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n);
    Eigen::MatrixXd S = A * A.transpose() + n * Eigen::MatrixXd::Identity(n, n);
    Eigen::VectorXd b = Eigen::VectorXd::Random(n);
    Eigen::MatrixXd L = S;
    L.triangularView<Eigen::StrictlyUpper>().setConstant(std::nan(""));  // never read
    REQUIRE(CholeskyLowerInPlace(L.data(), n, n));
    Eigen::VectorXd x = b;
    CholeskySolveInPlace(L.data(), n, n, x.data());
    const Eigen::VectorXd ref = S.llt().solve(b);
    CHECK((x - ref).norm() <= 1e-12 * ref.norm());
    CHECK((S * x - b).norm() <= 1e-10 * b.norm());
    Eigen::MatrixXd Lref = S.llt().matrixL();
    CHECK((L.triangularView<Eigen::Lower>().toDenseMatrix() - Lref).norm() <= 1e-12 * Lref.norm());
  }
  Eigen::MatrixXd indefinite = Eigen::MatrixXd::Identity(8, 8);
  indefinite(5, 5) = -1.0;
  CHECK_FALSE(CholeskyLowerInPlace(indefinite.data(), 8, 8));
  Eigen::MatrixXd singular = Eigen::MatrixXd::Zero(8, 8);
  CHECK_FALSE(CholeskyLowerInPlace(singular.data(), 8, 8));
  Eigen::MatrixXd nan = Eigen::MatrixXd::Identity(8, 8);
  nan(7, 2) = std::nan("");
  CHECK_FALSE(CholeskyLowerInPlace(nan.data(), 8, 8));
}

TEST_CASE("Solve is deterministic and refuses an observation of a pose out of range") {
  synth::Problem sp = SmallProblem(5, 60);
  const std::vector<SE3> poses0 = sp.poses;
  const std::vector<Vec3> landmarks0 = sp.landmarks;
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kHuber, 1.0};
  SolverOptions o;
  o.max_iterations = 8;
  const SolverSummary first = s.solver.Solve(&p, o);
  const std::vector<SE3> poses1 = sp.poses;
  const std::vector<Vec3> landmarks1 = sp.landmarks;
  sp.poses = poses0;
  sp.landmarks = landmarks0;
  const SolverSummary second = s.solver.Solve(&p, o);
  CHECK(first.final_cost == second.final_cost);  // bit for bit
  for (std::size_t i = 0; i < sp.poses.size(); ++i) CHECK(sp.poses[i].Matrix() == poses1[i].Matrix());
  for (std::size_t j = 0; j < sp.landmarks.size(); ++j) CHECK(sp.landmarks[j] == landmarks1[j]);

  sp.observations[5].pose = 99;
  const std::vector<SE3> before = sp.poses;
  p = sp.View();
  const SolverSummary bad = s.solver.Solve(&p, o);
  CHECK(bad.status.code() == StatusCode::kInvalidArgument);
  for (std::size_t i = 0; i < before.size(); ++i) CHECK(sp.poses[i].Matrix() == before[i].Matrix());
}

TEST_CASE("Schur step equals the dense solve with a dense pose prior and no fixed pose") {
  synth::Problem sp = SmallProblem(4, 30, 11);
  sp.fixed[0] = 0;  // the prior fixes the gauge
  // A random SPD prior on poses 0 and 1, linearised away from the current state.
  const int m = 12;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(m, m);
  Eigen::MatrixXd Hp = A * A.transpose() + 100.0 * Eigen::MatrixXd::Identity(m, m);
  Eigen::VectorXd bp = Eigen::VectorXd::Random(m);
  std::vector<double> H(Hp.data(), Hp.data() + m * m), b(bp.data(), bp.data() + m);
  std::uint32_t idx[2] = {0, 1};
  SE3 lin[2] = {SE3::Exp(Vec6::Constant(0.01)) * sp.poses[0], sp.poses[1]};
  PosePriorView prior;
  prior.num_poses = 2;
  prior.pose_index = idx;
  prior.linearization_point = lin;
  prior.H = H.data();
  prior.b = b.data();
  for (double mu : {1e-6, 1e-2}) {
    INFO("mu = " << mu);
    CheckStepMatchesDense(sp, H, b, prior, mu);
  }
}

TEST_CASE("GIVEN poses away from the prior's linearization point THEN the solver's gradient is that of its cost") {
  // The prior's cost is 0.5 dx'H dx + b'dx with dx_k = Log(T_k T0_k^-1), T <- Exp(d) T: its
  // gradient needs d(dx_k)/d(d_k) = Jl^-1(dx_k), not the identity (they agree only at T0).
  // The gradient is read off a step with D = I (min = max diagonal = 1) and a damping mu far
  // above the Hessian: step = -(S + mu I)^-1 g = -g / mu to 1e-5 relative.
  synth::Problem sp = SmallProblem(3, 20, 17);
  sp.fixed[0] = 0;
  const int m = 18;
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(m, m);
  // Strong enough to dominate the reprojection terms' gradient (~1e5 here).
  const Eigen::MatrixXd Hp = 1e4 * (A * A.transpose() + 100.0 * Eigen::MatrixXd::Identity(m, m));
  const Eigen::VectorXd bp = 1e5 * Eigen::VectorXd::Random(m);
  std::vector<double> H(Hp.data(), Hp.data() + m * m), b(bp.data(), bp.data() + m);
  std::uint32_t idx[3] = {0, 1, 2};
  Vec6 off;
  off << 0.3, -0.2, 0.25, 0.35, -0.3, 0.2;  // 0.3 m, 0.5 rad away: Jl^-1 is far from I
  SE3 lin[3] = {SE3::Exp(off) * sp.poses[0], SE3::Exp(-off) * sp.poses[1], sp.poses[2]};
  PosePriorView prior;
  prior.num_poses = 3;
  prior.pose_index = idx;
  prior.linearization_point = lin;
  prior.H = H.data();
  prior.b = b.data();
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.prior = prior;
  SolverOptions o;
  o.max_iterations = 0;  // sets the diagonal's clamps, moves nothing
  o.min_diagonal = o.max_diagonal = 1.0;
  (void)s.solver.Solve(&p, o);
  const double mu = 1e14;
  REQUIRE(s.solver.ComputeStep(&p, mu));
  double c0 = 0.0;
  REQUIRE(s.solver.Cost(p, &c0));
  for (std::uint32_t i = 0; i < 3; ++i) {
    const Vec6 g = -mu * s.solver.pose_step(i);
    Vec6 g_fd;
    for (int d = 0; d < 6; ++d) {
      const double h = 1e-6;
      const SE3 keep = sp.poses[i];
      double cp = 0.0, cm = 0.0;
      sp.poses[i] = SE3::Exp(h * Vec6::Unit(d)) * keep;
      REQUIRE(s.solver.Cost(p, &cp));
      sp.poses[i] = SE3::Exp(-h * Vec6::Unit(d)) * keep;
      REQUIRE(s.solver.Cost(p, &cm));
      sp.poses[i] = keep;
      g_fd(d) = (cp - cm) / (2.0 * h);
    }
    INFO("pose " << i << ": gradient " << g.transpose() << "; finite differences " << g_fd.transpose());
    CHECK((g - g_fd).norm() < 1e-4 * g_fd.norm());
  }
}

TEST_CASE("Schur step equals the dense solve with camera-frame point priors (carried observations)") {
  synth::Problem sp = SmallProblem(4, 30, 17);
  for (std::size_t a = 0; a < sp.observations.size(); a += 5) sp.observations[a].stereo = false;
  // Every third landmark carries a prior on one of the poses that observe it (the fixed one
  // too): a random SPD (or rank-2) 3x3 in that camera's frame, away from the estimate.
  std::vector<CameraPointPrior> cp(sp.landmarks.size());
  int on_free = 0;
  for (std::size_t j = 0; j < cp.size(); j += 3) {
    const std::uint32_t begin = sp.landmark_begin[j], end = sp.landmark_begin[j + 1];
    REQUIRE(end > begin);
    const BaObservation& o = sp.observations[begin + static_cast<std::uint32_t>(j) % (end - begin)];
    const Eigen::Matrix3d A = Eigen::Matrix3d::Random();
    cp[j].H = 100.0 * (A * A.transpose() + (j % 2 == 0 ? 1.0 : 0.0) * Mat3::Identity());
    if (j % 2 != 0) {
      cp[j].H.row(2).setZero();
      cp[j].H.col(2).setZero();
    }
    cp[j].b = Vec3::Random();
    cp[j].p0 = sp.poses[o.pose] * sp.landmarks[j] + 0.05 * Vec3::Random();
    cp[j].pose = o.pose;
    cp[j].active = true;
    on_free += sp.fixed[o.pose] == 0 ? 1 : 0;
  }
  CHECK(on_free > 3);
  for (double mu : {1e-6, 1e-2, 1.0}) {
    INFO("mu = " << mu);
    CheckStepMatchesDense(sp, {}, {}, PosePriorView{}, mu, cp.data());
  }
}

TEST_CASE("LM converges on a synthetic window with outliers, to the noise floor") {
  synth::Config cfg;  // N = 10, M = 400, 0.5 px noise, 5% outliers
  synth::Problem sp = synth::Make(cfg);
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kHuber, 1.0};
  SolverOptions o;
  o.max_iterations = 50;
  const SolverSummary sum = s.solver.Solve(&p, o);
  INFO("termination " << TerminationName(sum.termination) << " iterations " << sum.iterations
                      << " cost " << sum.initial_cost << " -> " << sum.final_cost);
  REQUIRE(sum.status.ok());
  CHECK(sum.termination == Termination::kConverged);
  CHECK(sum.final_cost < 0.2 * sum.initial_cost);
  double max_err = 0.0;
  for (std::size_t i = 0; i < sp.poses.size(); ++i)
    max_err = std::max(max_err, (sp.poses[i].Inverse().translation() - sp.poses_gt[i].Inverse().translation()).norm());
  CHECK(max_err < 0.01);  // metres, from 3 cm initial noise
  // Converged state is a stationary point: another solve changes nothing measurable.
  const SolverSummary again = s.solver.Solve(&p, o);
  CHECK(again.final_cost == Approx(sum.final_cost).epsilon(1e-5));
}

TEST_CASE("Solve never allocates") {
  synth::Config cfg;
  synth::Problem sp = synth::Make(cfg);
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kCauchy, 1.0};
  SolverOptions o;
  alloc_guard::NoAllocScope scope;
  for (int rep = 0; rep < 5; ++rep) {
    const SolverSummary sum = s.solver.Solve(&p, o);
    (void)sum;
  }
  REQUIRE_NO_ALLOCATIONS(scope);
}

namespace {
struct FakeClock {
  std::int64_t now = 0;
  std::int64_t step = 0;
  static std::int64_t Now(void* ctx) {
    auto* c = static_cast<FakeClock*>(ctx);
    c->now += c->step;
    return c->now;
  }
};
}  // namespace

TEST_CASE("Deadline: the solver stops early with an improved, valid state") {
  synth::Config cfg;
  cfg.pose_noise_m = 0.1;
  synth::Problem sp = synth::Make(cfg);
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kHuber, 1.0};
  SolverOptions o;
  o.max_iterations = 100;
  o.cost_tolerance = 0.0;
  o.gradient_tolerance = 0.0;
  o.step_tolerance = 0.0;
  FakeClock clock;
  clock.step = 1;  // every clock read advances 1 ns
  o.now = &FakeClock::Now;
  o.now_ctx = &clock;
  o.deadline_ns = 12;  // a handful of phases
  const SolverSummary sum = s.solver.Solve(&p, o);
  CHECK(sum.termination == Termination::kDeadline);
  CHECK(sum.iterations >= 1);
  CHECK(sum.iterations < 10);
  CHECK(sum.final_cost < sum.initial_cost);
  double check = 0.0;
  REQUIRE(s.solver.Cost(p, &check));
  CHECK(check == Approx(sum.final_cost).epsilon(1e-12));
  for (const SE3& T : sp.poses) CHECK(T.Matrix().allFinite());
  for (const Vec3& X : sp.landmarks) CHECK(X.allFinite());
}

TEST_CASE("The LM diagonal's clamps come from SolverOptions") {
  // One iteration from a perturbed start: with D clamped from below at 1e20 the damped step
  // is negligible and the cost barely moves; with the default clamp it drops.
  auto one_step = [](double min_diagonal) {
    synth::Problem sp = SmallProblem(4, 30);
    SizedSolver s(SizedSolver::For(sp));
    BaProblem p = sp.View();
    SolverOptions o;
    o.max_iterations = 1;
    o.min_diagonal = min_diagonal;
    o.max_diagonal = std::max(1e32, min_diagonal);
    return s.solver.Solve(&p, o);
  };
  const SolverSummary free = one_step(1e-6);
  const SolverSummary stiff = one_step(1e20);
  INFO("initial " << free.initial_cost << ", after one step " << free.final_cost << " (default clamp), "
                  << stiff.final_cost << " (D >= 1e20)");
  REQUIRE(free.initial_cost == stiff.initial_cost);
  CHECK(free.final_cost < 0.5 * free.initial_cost);
  CHECK(stiff.final_cost > 0.99 * stiff.initial_cost);
}

TEST_CASE("Refused problems leave the state untouched: no gauge, NaN observation") {
  synth::Problem sp = SmallProblem(4, 30);
  SizedSolver s(SizedSolver::For(sp));
  const std::vector<SE3> before = sp.poses;
  sp.fixed[0] = 0;
  BaProblem p = sp.View();
  SolverSummary sum = s.solver.Solve(&p, SolverOptions{});
  CHECK(sum.status.code() == StatusCode::kFailedPrecondition);
  CHECK(sum.termination == Termination::kRefused);
  CHECK(std::string(TerminationName(sum.termination)) == "refused");
  CHECK(std::string(sum.status.message()).find("gauge") != std::string::npos);
  sp.fixed[0] = 1;
  sp.observations[3].z.x() = std::numeric_limits<double>::quiet_NaN();
  p = sp.View();
  sum = s.solver.Solve(&p, SolverOptions{});
  CHECK(sum.termination == Termination::kRefused);
  CHECK(sum.status.code() == StatusCode::kNumericalFailure);
  for (std::size_t i = 0; i < before.size(); ++i) CHECK(sp.poses[i].Matrix() == before[i].Matrix());
}

TEST_CASE("A landmark seen only by fixed poses and rank-deficient landmarks do not break the solve") {
  synth::Problem sp = SmallProblem(5, 50);
  // Mono-only single observation landmark: its depth is unobservable (V rank 2).
  std::uint32_t j = 0;
  for (std::uint32_t a = sp.landmark_begin[j]; a < sp.landmark_begin[j + 1]; ++a) {
    sp.observations[a].stereo = false;
    sp.observations[a].active = a == sp.landmark_begin[j];
  }
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  SolverOptions o;
  o.max_iterations = 30;
  const SolverSummary sum = s.solver.Solve(&p, o);
  CHECK(sum.status.ok());
  CHECK(sum.final_cost < sum.initial_cost);
  for (const Vec3& X : sp.landmarks) CHECK(X.allFinite());
}

TEST_CASE("Far points (KITTI-like, 50-200 m) converge in world-xyz parameterisation") {
  // The justification of world xyz over anchored inverse depth (docs/estimator.md): with a
  // stereo rig every landmark starts from a finite triangulation, and LM with the landmark
  // block damped separately handles the flat depth direction of far points.
  synth::Config cfg;
  cfg.camera.fx = cfg.camera.fy = 718.0;
  cfg.camera.cx = 607.0;
  cfg.camera.cy = 185.0;
  cfg.camera.baseline = 0.54;
  cfg.camera.width = 1226;
  cfg.camera.height = 370;
  cfg.min_depth_m = 50.0;
  cfg.max_depth_m = 200.0;
  cfg.spacing_m = 1.0;  // KITTI-like speed
  cfg.num_poses = 10;
  cfg.num_landmarks = 300;
  cfg.outlier_fraction = 0.0;
  cfg.noise_px = 0.3;
  synth::Problem sp = synth::Make(cfg);
  // Initial depth errors are large: disparity 2-8 px with 0.3 px noise gives 5-15%.
  double worst_init = 0.0;
  for (std::size_t j = 0; j < sp.landmarks.size(); ++j)
    worst_init = std::max(worst_init, (sp.landmarks[j] - sp.landmarks_gt[j]).norm());
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kHuber, 1.0};
  SolverOptions o;
  o.max_iterations = 100;
  const SolverSummary sum = s.solver.Solve(&p, o);
  INFO(TerminationName(sum.termination) << " it " << sum.iterations << " cost " << sum.initial_cost
                                        << " -> " << sum.final_cost << " worst initial landmark error "
                                        << worst_init << " m");
  REQUIRE(sum.status.ok());
  CHECK(sum.termination == Termination::kConverged);
  const double residuals = 3.0 * static_cast<double>(sp.observations.size());
  // At the optimum the cost is about 0.5 * residuals * noise^2 (sigma 1 px, noise 0.3 px).
  CHECK(sum.final_cost < 0.5 * residuals * 0.3 * 0.3 * 1.5);
  double max_err = 0.0;
  for (std::size_t i = 0; i < sp.poses.size(); ++i)
    max_err = std::max(max_err, (sp.poses[i].Inverse().translation() - sp.poses_gt[i].Inverse().translation()).norm());
  CHECK(max_err < 0.1);  // far points carry little translation: ~1% of the 9 m path
  for (const Vec3& X : sp.landmarks) CHECK(X.allFinite());
}
