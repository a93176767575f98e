#include "mg_levels.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "estimator/ba/dense_cholesky.hpp"

namespace swba::mg {
namespace {

using Vec = Eigen::Map<Vec6>;
using CVec = Eigen::Map<const Vec6>;

double Norm(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}
double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

}  // namespace

const char* InnerSolverName(InnerSolver s) {
  switch (s) {
    case InnerSolver::kMultigridPcg: return "mg-pcg";
    case InnerSolver::kJacobiPcg: return "jacobi-pcg";
    case InnerSolver::kVCycle: return "v-cycle";
    case InnerSolver::kSparseCholesky: return "sparse-cholesky";
  }
  return "?";
}

void Hierarchy::Setup(const BlockCsr& fine, const std::vector<double>& times, const HierarchyOptions& o) {
  opt_ = o;
  levels_.clear();
  levels_.emplace_back();
  levels_[0].A = fine;
  levels_[0].times = times;
  // A level of n nodes keeps ceil((n - 1) / k) + 1 controls: with k >= 2 that is fewer
  // than n while n > 2, so the loop ends; the options are clamped to where that holds.
  opt_.control_spacing = std::max(opt_.control_spacing, 2);
  opt_.coarsest_nodes = std::max(opt_.coarsest_nodes, 2);
  while (levels_.back().A.n > static_cast<std::uint32_t>(opt_.coarsest_nodes)) {
    const std::uint32_t before = levels_.back().A.n;
    SetupCoarse(levels_.size() - 1);
    if (levels_.back().A.n >= before) break;
  }
  for (Level& L : levels_) L.diag_inv.assign(L.A.n, Mat6::Identity());
}

// Builds level l + 1 from level l: its controls, the rows of P_l, the coarse pattern and
// the Galerkin map from each fine block (i, j) to the coarse blocks (c_i, c_j).
void Hierarchy::SetupCoarse(std::size_t l) {
  std::vector<std::uint32_t> controls;
  std::vector<InterpRow> rows;
  BuildInterpolation(levels_[l].times, opt_.control_spacing, &controls, &rows);
  Level C;
  for (std::uint32_t c : controls) C.times.push_back(levels_[l].times[c]);
  const BlockCsr& F = levels_[l].A;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::uint32_t i = 0; i < F.n; ++i) {
    const std::uint32_t ci[2] = {rows[i].c0, rows[i].c1};
    for (std::uint32_t s = F.row_begin[i]; s < F.row_begin[i + 1]; ++s) {
      const std::uint32_t cj[2] = {rows[F.col[s]].c0, rows[F.col[s]].c1};
      for (std::uint32_t a : ci)
        for (std::uint32_t b : cj) pairs.emplace_back(a, b);
    }
  }
  C.A.BuildPattern(static_cast<std::uint32_t>(controls.size()), &pairs);
  Level& L = levels_[l];
  L.rows = rows;
  L.map_begin.assign(F.val.size() + 1, 0);
  L.map_slot.clear();
  L.map_w.clear();
  for (std::uint32_t i = 0; i < F.n; ++i) {
    const InterpRow& ri = rows[i];
    for (std::uint32_t s = F.row_begin[i]; s < F.row_begin[i + 1]; ++s) {
      const InterpRow& rj = rows[F.col[s]];
      const std::uint32_t ca[2] = {ri.c0, ri.c1}, cb[2] = {rj.c0, rj.c1};
      const double wa[2] = {ri.w0, ri.w1}, wb[2] = {rj.w0, rj.w1};
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) {
          if (wa[a] == 0.0 || wb[b] == 0.0) continue;
          L.map_slot.push_back(C.A.Find(ca[a], cb[b]));
          L.map_w.push_back(wa[a] * wb[b]);
        }
      L.map_begin[s + 1] = static_cast<std::uint32_t>(L.map_slot.size());
    }
  }
  levels_.push_back(std::move(C));
}

bool Hierarchy::Build(bool need_coarse) {
  const std::size_t last = need_coarse ? levels_.size() - 1 : 0;
  for (std::size_t l = 0; l < last; ++l) {
    const Level& F = levels_[l];
    BlockCsr& C = levels_[l + 1].A;
    C.SetZero();
    for (std::size_t s = 0; s < F.A.val.size(); ++s) {
      for (std::uint32_t m = F.map_begin[s]; m < F.map_begin[s + 1]; ++m) {
        C.val[F.map_slot[m]].noalias() += F.map_w[m] * F.A.val[s];
      }
    }
  }
  for (std::size_t l = 0; l <= last; ++l) {
    Level& L = levels_[l];
    for (std::uint32_t i = 0; i < L.A.n; ++i) {
      Eigen::LLT<Mat6> llt(L.A.val[L.A.diag[i]]);
      if (llt.info() != Eigen::Success) return false;
      L.diag_inv[i] = llt.solve(Mat6::Identity());
    }
  }
  if (!need_coarse) return true;
  const BlockCsr& A = levels_.back().A;
  dense_dim_ = static_cast<int>(6 * A.n);
  dense_.assign(static_cast<std::size_t>(dense_dim_) * static_cast<std::size_t>(dense_dim_), 0.0);
  Eigen::Map<Eigen::MatrixXd> D(dense_.data(), dense_dim_, dense_dim_);
  for (std::uint32_t i = 0; i < A.n; ++i) {
    for (std::uint32_t s = A.row_begin[i]; s < A.row_begin[i + 1]; ++s) {
      D.block<6, 6>(6 * i, 6 * A.col[s]) = A.val[s];
    }
  }
  return CholeskyLowerInPlace(dense_.data(), dense_dim_, dense_dim_);
}

void Hierarchy::Smooth(const Level& L, const std::vector<double>& b, std::vector<double>* x, bool forward) const {
  const BlockCsr& A = L.A;
  for (std::uint32_t k = 0; k < A.n; ++k) {
    const std::uint32_t i = forward ? k : A.n - 1 - k;
    Vec6 acc = CVec(b.data() + 6 * i);
    for (std::uint32_t s = A.row_begin[i]; s < A.row_begin[i + 1]; ++s) {
      if (A.col[s] != i) acc.noalias() -= A.val[s] * CVec(x->data() + 6 * A.col[s]);
    }
    Vec(x->data() + 6 * i) = L.diag_inv[i] * acc;
  }
}

void Hierarchy::VCycle(int l, const std::vector<double>& b, std::vector<double>* x) {
  Level& L = levels_[static_cast<std::size_t>(l)];
  x->assign(b.size(), 0.0);
  if (static_cast<std::size_t>(l) + 1 == levels_.size()) {
    *x = b;
    CholeskySolveInPlace(dense_.data(), dense_dim_, dense_dim_, x->data());
    return;
  }
  for (int s = 0; s < opt_.pre_sweeps; ++s) Smooth(L, b, x, true);
  L.A.Multiply(*x, &L.r);
  for (std::size_t k = 0; k < b.size(); ++k) L.r[k] = b[k] - L.r[k];
  // Restriction of the residual: bc = P^T r.
  const std::uint32_t nc = levels_[static_cast<std::size_t>(l) + 1].A.n;
  L.bc.assign(6 * static_cast<std::size_t>(nc), 0.0);
  for (std::uint32_t i = 0; i < L.A.n; ++i) {
    const InterpRow& row = L.rows[i];
    Vec(L.bc.data() + 6 * row.c0) += row.w0 * CVec(L.r.data() + 6 * i);
    if (row.w1 != 0.0) Vec(L.bc.data() + 6 * row.c1) += row.w1 * CVec(L.r.data() + 6 * i);
  }
  VCycle(l + 1, L.bc, &L.xc);
  // Prolongation: x += P xc (the interpolated corrections).
  for (std::uint32_t i = 0; i < L.A.n; ++i) {
    const InterpRow& row = L.rows[i];
    Vec(x->data() + 6 * i) += row.w0 * CVec(L.xc.data() + 6 * row.c0) + row.w1 * CVec(L.xc.data() + 6 * row.c1);
  }
  for (int s = 0; s < opt_.post_sweeps; ++s) Smooth(L, b, x, false);
}

void Hierarchy::ApplyPreconditioner(InnerSolver s, const std::vector<double>& r, std::vector<double>* z) {
  if (s == InnerSolver::kMultigridPcg) {
    VCycle(0, r, z);
    return;
  }
  const Level& L = levels_[0];
  z->assign(r.size(), 0.0);
  for (std::uint32_t i = 0; i < L.A.n; ++i) Vec(z->data() + 6 * i) = L.diag_inv[i] * CVec(r.data() + 6 * i);
}

// The fine system's lower triangle as a sparse matrix; the ordering and the symbolic
// factorization are computed once (the pattern does not change between iterations).
InnerResult Hierarchy::SolveSparse(const std::vector<double>& b, std::vector<double>* x) {
  InnerResult res;
  const BlockCsr& A = levels_[0].A;
  std::vector<Eigen::Triplet<double>> trip;
  for (std::uint32_t i = 0; i < A.n; ++i) {
    for (std::uint32_t s = A.row_begin[i]; s < A.row_begin[i + 1]; ++s) {
      if (A.col[s] > i) continue;
      for (int c = 0; c < 6; ++c)
        for (int r = 0; r < 6; ++r) {
          const int gr = static_cast<int>(6 * i) + r, gc = static_cast<int>(6 * A.col[s]) + c;
          if (gr >= gc) trip.emplace_back(gr, gc, A.val[s](r, c));
        }
    }
  }
  const int n = static_cast<int>(6 * A.n);
  Eigen::SparseMatrix<double> M(n, n);
  M.setFromTriplets(trip.begin(), trip.end());
  if (!sparse_analyzed_) {
    sparse_.analyzePattern(M);
    sparse_analyzed_ = true;
  }
  sparse_.factorize(M);
  if (sparse_.info() != Eigen::Success) return res;
  const Eigen::VectorXd sol = sparse_.solve(Eigen::Map<const Eigen::VectorXd>(b.data(), n));
  x->assign(sol.data(), sol.data() + n);
  res.ok = true;
  res.iterations = 1;
  std::vector<double> ax;
  A.Multiply(*x, &ax);
  double rn = 0.0, bn = 0.0;
  for (std::size_t k = 0; k < b.size(); ++k) {
    rn += (b[k] - ax[k]) * (b[k] - ax[k]);
    bn += b[k] * b[k];
  }
  res.residual_ratio = bn > 0.0 ? std::sqrt(rn / bn) : 0.0;
  return res;
}

InnerResult Hierarchy::Solve(InnerSolver s, const std::vector<double>& b, double forcing, int max_iterations,
                             std::vector<double>* x) {
  InnerResult res;
  res.ok = true;
  const BlockCsr& A = levels_[0].A;
  const double bnorm = Norm(b);
  x->assign(b.size(), 0.0);
  if (bnorm == 0.0) {
    res.residual_ratio = 0.0;
    return res;
  }
  if (s == InnerSolver::kSparseCholesky) return SolveSparse(b, x);
  pcg_r_ = b;
  if (s == InnerSolver::kVCycle) {
    while (res.iterations < max_iterations) {
      VCycle(0, pcg_r_, &pcg_z_);
      for (std::size_t k = 0; k < x->size(); ++k) (*x)[k] += pcg_z_[k];
      ++res.iterations;
      A.Multiply(*x, &pcg_q_);
      for (std::size_t k = 0; k < b.size(); ++k) pcg_r_[k] = b[k] - pcg_q_[k];
      res.residual_ratio = Norm(pcg_r_) / bnorm;
      if (res.residual_ratio <= forcing) break;
    }
    return res;
  }
  ApplyPreconditioner(s, pcg_r_, &pcg_z_);
  pcg_p_ = pcg_z_;
  double rz = Dot(pcg_r_, pcg_z_);
  while (res.iterations < max_iterations) {
    A.Multiply(pcg_p_, &pcg_q_);
    const double pq = Dot(pcg_p_, pcg_q_);
    if (!(pq > 0.0)) break;
    const double alpha = rz / pq;
    for (std::size_t k = 0; k < b.size(); ++k) {
      (*x)[k] += alpha * pcg_p_[k];
      pcg_r_[k] -= alpha * pcg_q_[k];
    }
    ++res.iterations;
    res.residual_ratio = Norm(pcg_r_) / bnorm;
    if (res.residual_ratio <= forcing) break;
    ApplyPreconditioner(s, pcg_r_, &pcg_z_);
    const double rz_new = Dot(pcg_r_, pcg_z_);
    const double beta = rz_new / rz;
    rz = rz_new;
    for (std::size_t k = 0; k < b.size(); ++k) pcg_p_[k] = pcg_z_[k] + beta * pcg_p_[k];
  }
  return res;
}

}  // namespace swba::mg
