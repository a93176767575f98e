// The marginal covariance of one pose of a solved problem (solver.hpp, PoseCovariance).
//
// At the solution the problem's cost is, to second order, a Gaussian with information
// H = J^T J over (poses, landmarks) (the Gauss-Newton Hessian, with the relative-pose
// factors and the marginalization prior in it). The landmarks are eliminated exactly as in
// a solver iteration, which leaves the reduced camera system
//   S = U - sum_j W_j V_j^-1 W_j^T       (+ relative-pose and prior blocks)
// the information of the free poses with the landmarks marginalized out (the Schur
// complement). The marginal covariance of pose i is the (i, i) 6x6 block of S^-1, read off
// six solves S x = e_(6i+d) with the Cholesky factor. The derivation and what the gauge
// (a fixed pose) means for it: docs/estimator.md, "The newest pose's covariance".
#include <cmath>

#include "estimator/ba/dense_cholesky.hpp"
#include "estimator/ba/solver.hpp"

namespace swba {

namespace {
// No damping: the Hessian itself. A landmark whose 3x3 block is not positive definite (a
// single mono view) is left out by InvertDampedLandmark's determinant test, as in a solver
// iteration at the smallest damping; its information on the poses is then not counted, which
// can only make the covariance larger. (A relative damping of 1e-9 of the diagonal moved the
// synthetic test's covariances by 5e-6 relative: the weak directions dominate them.)
constexpr double kCovarianceDamping = 0.0;
}  // namespace

bool BaSolver::PoseCovariance(BaProblem* problem, std::uint32_t pose, Mat6* cov) noexcept {
  const BaProblem& p = *problem;
  if (pose >= p.num_poses || !AssignBlocks(p).ok() || !OrderByPose(p).ok()) return false;
  const int b = block_[pose];
  if (b < 0) return false;  // held fixed: it has no covariance of its own in this problem
  double cost = 0.0;
  if (!Linearize(p, &cost)) return false;
  OrderLandmarks(p);
  BuildReducedSystem(p, kCovarianceDamping);
  const int n = 6 * n_blocks_;
  if (!CholeskyLowerInPlace(S_, n, n)) return false;
  for (int d = 0; d < 6; ++d) {
    for (int r = 0; r < n; ++r) rhs_[r] = 0.0;
    rhs_[6 * b + d] = 1.0;
    CholeskySolveInPlace(S_, n, n, rhs_);
    for (int r = 0; r < 6; ++r) (*cov)(r, d) = rhs_[6 * b + r];
  }
  const Mat6 c = *cov;
  *cov = 0.5 * (c + c.transpose());  // (in place would alias)
  return cov->allFinite();
}

bool BaSolver::PosePairCovariance(BaProblem* problem, std::uint32_t pose_a, std::uint32_t pose_b,
                                  Mat12* cov) noexcept {
  // The (a, b) 12x12 block of S^-1 from twelve solves with S's Cholesky factor; a fixed pose
  // has no variance of its own in the problem: its rows and columns are zero.
  const BaProblem& p = *problem;
  if (pose_a >= p.num_poses || pose_b >= p.num_poses || pose_a == pose_b) return false;
  if (!AssignBlocks(p).ok() || !OrderByPose(p).ok()) return false;
  const int blocks[2] = {block_[pose_a], block_[pose_b]};
  if (blocks[0] < 0 && blocks[1] < 0) return false;
  double cost = 0.0;
  if (!Linearize(p, &cost)) return false;
  OrderLandmarks(p);
  BuildReducedSystem(p, kCovarianceDamping);
  const int n = 6 * n_blocks_;
  if (!CholeskyLowerInPlace(S_, n, n)) return false;
  cov->setZero();
  for (int c = 0; c < 2; ++c) {
    if (blocks[c] < 0) continue;
    for (int d = 0; d < 6; ++d) {
      for (int r = 0; r < n; ++r) rhs_[r] = 0.0;
      rhs_[6 * blocks[c] + d] = 1.0;
      CholeskySolveInPlace(S_, n, n, rhs_);
      for (int rb = 0; rb < 2; ++rb) {
        if (blocks[rb] < 0) continue;
        for (int r = 0; r < 6; ++r) (*cov)(6 * rb + r, 6 * c + d) = rhs_[6 * blocks[rb] + r];
      }
    }
  }
  const Mat12 m = *cov;
  *cov = 0.5 * (m + m.transpose());
  return cov->allFinite();
}

}  // namespace swba
