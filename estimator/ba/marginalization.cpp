#include "estimator/ba/marginalization.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "common/assert.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/geometry/types.hpp"

namespace swba {

namespace {
constexpr int kMaxDim = 6 * static_cast<int>(kMaxKeyframes);
using DenseMax = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, kMaxDim>;
using VecMax = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDim, 1>;
}  // namespace

MarginalizeResult MarginalizeLeading(const double* H_in, const double* b_in, int n, int m,
                                     double* H_out, double* b_out) noexcept {
  SWBA_ASSERT(m >= 0 && m <= 6 && n - m <= kMaxDim && n >= m);
  MarginalizeResult res;
  const int nr = n - m;
  Eigen::Map<const Eigen::MatrixXd> H(H_in, n, n);
  Eigen::Map<const Eigen::VectorXd> b(b_in, n);
  DenseMax Hr = H.bottomRightCorner(nr, nr);
  VecMax br = b.tail(nr);
  if (m > 0) {
    using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 6, 6>;
    const Small Hmm = H.topLeftCorner(m, m);
    Eigen::SelfAdjointEigenSolver<Small> es(0.5 * (Hmm + Hmm.transpose()));
    const auto& ev = es.eigenvalues();
    const double tol = 1e-9 * std::fmax(ev.cwiseAbs().maxCoeff(), 1e-300);
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 6, 1> inv(m);
    for (int d = 0; d < m; ++d) inv(d) = ev(d) > tol ? 1.0 / ev(d) : 0.0;
    const Small pinv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    using Tall = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxDim, 6>;
    const Tall Hrm = H.bottomLeftCorner(nr, m);
    const Tall T = Hrm * pinv;
    Hr.noalias() -= T * Hrm.transpose();
    br.noalias() -= T * b.head(m);
  }
  DenseMax S = 0.5 * (Hr + Hr.transpose());
  if (nr > 0) {
    Eigen::SelfAdjointEigenSolver<DenseMax> es(S);
    if (es.info() == Eigen::Success) {
      const VecMax& ev = es.eigenvalues();
      res.min_eigenvalue = ev.minCoeff();
      if (res.min_eigenvalue < 0.0) {
        S.noalias() = es.eigenvectors() * ev.cwiseMax(0.0).asDiagonal() * es.eigenvectors().transpose();
        res.psd_repaired = true;
      }
      // Along a direction the prior does not observe (an eigenvalue at or below the same
      // relative tolerance as above, the clamped ones included) b must be zero too, or the
      // prior's cost 0.5 dx'H dx + b'dx is linear there and unbounded below. In exact
      // arithmetic b = J'r lies in the range of H = J'J; what is removed is rounding.
      const double tol = 1e-9 * std::fmax(ev.cwiseAbs().maxCoeff(), 1e-300);
      for (int d = 0; d < nr; ++d) {
        if (ev(d) > tol) continue;
        const auto u = es.eigenvectors().col(d);
        br.noalias() -= u.dot(br) * u;
        res.b_projected = true;
      }
    }
  }
  Eigen::Map<Eigen::MatrixXd>(H_out, nr, nr) = S;
  Eigen::Map<Eigen::VectorXd>(b_out, nr) = br;
  return res;
}

int EliminatePoint(const double* V_in, const double* g_in, const double* const* W_in, const int* pose_index, int m,
                   int n, double* H_io, double* b_io) noexcept {
  using Mat63 = Eigen::Matrix<double, 6, 3>;
  const Eigen::Map<const Mat3> V(V_in);
  const Eigen::Map<const Vec3> g(g_in);
  Eigen::Map<Eigen::MatrixXd> H(H_io, n, n);
  Eigen::Map<Eigen::VectorXd> b(b_io, n);
  if (!V.allFinite() || !g.allFinite()) return 0;
  const Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (V + V.transpose()));
  const Vec3& ev = es.eigenvalues();
  const double tol = 1e-9 * std::fmax(ev.cwiseAbs().maxCoeff(), 1e-300);
  Vec3 inv;
  int rank = 0;
  for (int d = 0; d < 3; ++d) {
    inv(d) = ev(d) > tol ? 1.0 / ev(d) : 0.0;
    rank += ev(d) > tol ? 1 : 0;
  }
  if (rank == 0) return 0;
  const Mat3 Vinv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  for (int a = 0; a < m; ++a) {
    const Mat63 Y = Eigen::Map<const Mat63>(W_in[a]) * Vinv;
    b.segment<6>(6 * pose_index[a]).noalias() -= Y * g;
    for (int c = 0; c < m; ++c) {
      H.block<6, 6>(6 * pose_index[a], 6 * pose_index[c]).noalias() -= Y * Eigen::Map<const Mat63>(W_in[c]).transpose();
    }
  }
  return rank;
}

}  // namespace swba
