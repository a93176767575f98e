// The multigrid hierarchy of reduced camera systems and its linear solvers
// (docs/multigrid.md).
//
// Level 0 is the fine reduced camera system S (landmarks eliminated, one node per free
// camera). Level l + 1 has one node per control of level l (every k-th node and the last)
// and the Galerkin operator A_{l+1} = P_l^T A_l P_l, where P_l is the interpolation of
// interpolation.hpp: the coarse level is a Schur-complement summary of all the fine
// measurements on the controls, built from A_l alone (the measurements are restricted with
// the state; no coarse level touches an observation). The coarsest level is solved by
// dense Cholesky.
//
// V-cycle on level l for A_l x = b:  x = 0; pre_sweeps forward block Gauss-Seidel sweeps;
// r = b - A_l x; x += P_l VCycle_{l+1}(P_l^T r); post_sweeps backward block Gauss-Seidel
// sweeps. With equal pre and post sweeps it is a symmetric operator and serves as the
// preconditioner of conjugate gradients.
#pragma once

#include <Eigen/SparseCholesky>
#include <cstdint>
#include <vector>

#include "block_csr.hpp"
#include "interpolation.hpp"

namespace swba::mg {

enum class InnerSolver : std::uint8_t {
  kMultigridPcg,  // conjugate gradients preconditioned by one V-cycle
  kJacobiPcg,     // conjugate gradients preconditioned by the 6x6 block diagonal
  kVCycle,        // stationary: repeated V-cycles on the residual
  kSparseCholesky,  // reference: sparse direct LL^T of the fine system (AMD ordering)
};
const char* InnerSolverName(InnerSolver s);

struct HierarchyOptions {
  int control_spacing = 4;  // k: controls every k nodes (>= 2; smaller is taken as 2)
  int coarsest_nodes = 64;  // solve densely at or below this many nodes (>= 2; smaller is taken as 2)
  int pre_sweeps = 1;       // forward block Gauss-Seidel sweeps before the coarse correction
  int post_sweeps = 1;      // backward sweeps after it
};

struct InnerResult {
  bool ok = false;           // false: a diagonal block or the coarsest system not positive definite
  int iterations = 0;        // CG iterations or V-cycles
  double residual_ratio = 1.0;  // |b - A x| / |b| at exit
};

class Hierarchy {
 public:
  // `fine` holds the fine pattern (values filled later through fine()); `times` per node.
  void Setup(const BlockCsr& fine, const std::vector<double>& times, const HierarchyOptions& o);
  BlockCsr& fine() { return levels_[0].A; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  std::uint32_t nodes(int l) const { return levels_[static_cast<std::size_t>(l)].A.n; }
  const BlockCsr& matrix(int l) const { return levels_[static_cast<std::size_t>(l)].A; }
  const std::vector<InterpRow>& rows(int l) const { return levels_[static_cast<std::size_t>(l)].rows; }

  // Restricts level 0's values down the hierarchy and factors the diagonal blocks and the
  // coarsest system. False if one of them is not positive definite.
  bool Build(bool need_coarse);
  InnerResult Solve(InnerSolver s, const std::vector<double>& b, double forcing, int max_iterations,
                    std::vector<double>* x);
  // One V-cycle from x = 0 on level l (public for tests).
  void VCycle(int l, const std::vector<double>& b, std::vector<double>* x);

 private:
  struct Level {
    BlockCsr A;
    std::vector<Mat6> diag_inv;
    // Interpolation from the next coarser level (empty on the coarsest).
    std::vector<InterpRow> rows;
    std::vector<double> times;
    // Galerkin map: fine slot s adds w * A(s) into coarse slots map_slot[map_begin[s]..).
    std::vector<std::uint32_t> map_begin, map_slot;
    std::vector<double> map_w;
    std::vector<double> r, bc, xc;  // scratch
  };
  void SetupCoarse(std::size_t l);
  void Smooth(const Level& L, const std::vector<double>& b, std::vector<double>* x, bool forward) const;
  InnerResult SolveSparse(const std::vector<double>& b, std::vector<double>* x);
  void ApplyPreconditioner(InnerSolver s, const std::vector<double>& r, std::vector<double>* z);

  HierarchyOptions opt_;
  std::vector<Level> levels_;
  std::vector<double> dense_;  // coarsest system, column-major, factored
  int dense_dim_ = 0;
  Eigen::SimplicialLLT<Eigen::SparseMatrix<double>, Eigen::Lower> sparse_;
  bool sparse_analyzed_ = false;
  std::vector<double> pcg_r_, pcg_z_, pcg_p_, pcg_q_;
};

}  // namespace swba::mg
