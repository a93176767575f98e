// BaSolver::PoseCovariance: the marginal covariance of one pose from the reduced camera
// system equals the pose's block of the inverse of the full (poses + landmarks) Gauss-Newton
// Hessian, built densely here from the camera model's Jacobians, with a relative-pose factor
// and a dense pose prior in it; and it does not allocate.
#include <Eigen/Dense>
#include <cmath>
#include <utility>
#include <vector>

#include "estimator/ba/solver.hpp"
#include "estimator_test_util.hpp"
#include "test_support.hpp"

using namespace swba;
using swba::test::SizedSolver;

namespace {

// The full Gauss-Newton Hessian over [free poses, landmarks] (no robust loss: LossType
// kNone), plus the relative factors and a prior whose linearization points are the current
// poses (its Jacobian is then the identity).
Eigen::MatrixXd DenseHessian(const BaProblem& p, const Eigen::MatrixXd& H_prior, std::vector<int>* block_out) {
  std::vector<int> block(p.num_poses, -1);
  int nb = 0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i)
    if (!p.pose_fixed[i]) block[i] = nb++;
  const int np = 6 * nb, n = np + 3 * static_cast<int>(p.num_landmarks);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& o = p.observations[a];
    if (!o.active) continue;
    Vec3 uvu;
    Mat36 Jp;
    Mat3 Jx;
    REQUIRE(p.camera.ProjectWorld(p.poses[o.pose], p.landmarks[o.landmark], &uvu, &Jp, &Jx).ok());
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(3, n);
    if (block[o.pose] >= 0) J.block(0, 6 * block[o.pose], 3, 6) = Jp / p.sigma_px;
    J.block(0, np + 3 * static_cast<int>(o.landmark), 3, 3) = Jx / p.sigma_px;
    if (!o.stereo) J.row(2).setZero();
    H += J.transpose() * J;
  }
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    Mat6 Ja, Jb;
    (void)f.Evaluate(p.poses[f.a], p.poses[f.b], &Ja, &Jb);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(6, n);
    if (block[f.a] >= 0) J.block(0, 6 * block[f.a], 6, 6) = Ja;
    if (block[f.b] >= 0) J.block(0, 6 * block[f.b], 6, 6) = Jb;
    H += J.transpose() * J;
  }
  for (std::uint32_t k = 0; k < p.prior.num_poses; ++k) {
    for (std::uint32_t l = 0; l < p.prior.num_poses; ++l) {
      const int bk = block[p.prior.pose_index[k]], bl = block[p.prior.pose_index[l]];
      if (bk >= 0 && bl >= 0) H.block<6, 6>(6 * bk, 6 * bl) += H_prior.block<6, 6>(6 * k, 6 * l);
    }
  }
  *block_out = block;
  return H;
}

}  // namespace

TEST_CASE("PoseCovariance equals the block of the inverse of the full Hessian") {
  synth::Config cfg;
  cfg.num_poses = 5;
  cfg.num_landmarks = 60;
  cfg.outlier_fraction = 0.0;
  cfg.seed = 11;
  synth::Problem sp = synth::Make(cfg);
  for (std::size_t a = 0; a < sp.observations.size(); a += 5) sp.observations[a].stereo = false;
  RelativePoseFactor f;
  f.a = 3;
  f.b = 4;
  f.T_ab = sp.poses_gt[3] * sp.poses_gt[4].Inverse();
  f.sqrt_info = SqrtInfoFromSigmas(0.05, 0.01);
  sp.relative.push_back(f);
  SizedSolver s(SizedSolver::For(sp));
  BaProblem p = sp.View();
  p.loss = RobustLoss{LossType::kNone, 1.0};
  // A dense prior over poses 1 and 2 (a marginalization's shape: coupled, PSD), at the
  // current poses.
  Eigen::MatrixXd A = Eigen::MatrixXd::Random(12, 12);
  const Eigen::MatrixXd Hp = 50.0 * (A * A.transpose()) / 12.0;
  std::vector<double> Hp_data(Hp.data(), Hp.data() + 144), bp_data(12, 0.0);
  const std::uint32_t prior_index[2] = {1, 2};
  const SE3 prior_T0[2] = {p.poses[1], p.poses[2]};
  p.prior.num_poses = 2;
  p.prior.pose_index = prior_index;
  p.prior.linearization_point = prior_T0;
  p.prior.H = Hp_data.data();
  p.prior.b = bp_data.data();

  std::vector<int> block;
  const Eigen::MatrixXd H = DenseHessian(p, Hp, &block);
  const std::uint64_t violations_before = swba::alloc_guard::ViolationCount();
  const Eigen::MatrixXd Sigma = H.ldlt().solve(Eigen::MatrixXd::Identity(H.rows(), H.cols()));
  for (std::uint32_t pose : {4u, 2u, 1u}) {
    Mat6 cov;
    swba::alloc_guard::Forbid();
    const bool ok = s.solver.PoseCovariance(&p, pose, &cov);
    swba::alloc_guard::Allow();
    REQUIRE(ok);
    const Mat6 ref = Sigma.block<6, 6>(6 * block[pose], 6 * block[pose]);
    const double rel = (cov - ref).norm() / ref.norm();
    INFO("pose " << pose << ": relative difference " << rel << ", |Sigma| " << ref.norm());
    CHECK(rel < 1e-9);
    CHECK((cov - cov.transpose()).norm() == 0.0);
    CHECK(Eigen::LLT<Mat6>(cov).info() == Eigen::Success);
  }
  // The joint marginal of two poses: the (a, b) blocks of the same inverse.
  for (const auto& pair : {std::pair<std::uint32_t, std::uint32_t>{4u, 2u}, {1u, 3u}}) {
    Mat12 joint;
    swba::alloc_guard::Forbid();
    const bool ok = s.solver.PosePairCovariance(&p, pair.first, pair.second, &joint);
    swba::alloc_guard::Allow();
    REQUIRE(ok);
    const int ba = 6 * block[pair.first], bb = 6 * block[pair.second];
    Mat12 ref;
    ref << Sigma.block<6, 6>(ba, ba), Sigma.block<6, 6>(ba, bb), Sigma.block<6, 6>(bb, ba), Sigma.block<6, 6>(bb, bb);
    const double rel = (joint - ref).norm() / ref.norm();
    INFO("poses " << pair.first << ", " << pair.second << ": relative difference " << rel);
    CHECK(rel < 1e-9);
  }
  // With the fixed pose: its rows and columns are zero, the other block its marginal.
  Mat12 with_fixed;
  REQUIRE(s.solver.PosePairCovariance(&p, 0, 4, &with_fixed));
  CHECK(with_fixed.topRows<6>().norm() == 0.0);
  CHECK((with_fixed.block<6, 6>(6, 6) - Sigma.block<6, 6>(6 * block[4], 6 * block[4])).norm() <
        1e-9 * Sigma.block<6, 6>(6 * block[4], 6 * block[4]).norm());
  CHECK(swba::alloc_guard::ViolationCount() == violations_before);
  // The fixed pose (the gauge) has no covariance of its own here.
  Mat6 cov;
  CHECK_FALSE(s.solver.PoseCovariance(&p, 0, &cov));
}
