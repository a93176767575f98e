// The reduced camera system of the Schur-complement solver (see solver.hpp,
// docs/estimator.md): the landmarks eliminated into S, its Cholesky solve and the
// back-substitution of the landmark steps.
//
// Normal equations of one LM iteration, poses p (free ones only) and landmarks l:
//
//   [ U + mu D_p      W     ] [dp]     [g_p]        U = sum F^T F     (6x6 per pose)
//   [ W^T        V + mu D_l ] [dl] = - [g_l]        V = sum E^T E     (3x3 per landmark)
//                                                  W = F^T E          (6x3 per observation)
//
// V is block diagonal, so landmarks are eliminated one 3x3 block at a time:
//
//   S = U + mu D_p - sum_j W_j (V_j + mu D_j)^-1 W_j^T       (dense 6n x 6n)
//   S dp = -g_p + sum_j W_j (V_j + mu D_j)^-1 g_j
//   dl_j = (V_j + mu D_j)^-1 (-g_j - W_j^T dp)
//
// For landmark j seen by poses a < b < ..., the only blocks it touches are S_ab. With
// Y_a = -W_aj (V_j + mu D_j)^-1 (6x3, once per landmark and pose) the lower triangle gets
//
//          a          b
//   a [ Y_a W_a^T      .     ]       lower triangle only; the Cholesky reads only it.
//   b [ Y_b W_a^T  Y_b W_b^T ]
//
// Stacking the Y_b of consecutive poses b = a, a+1, ... makes block column a one contiguous
// run of rows, as in S's column-major storage, so the update of a block column is a rank-3
// update of a tall column segment: AddRank3 (schur_kernels.hpp), 12 rows (two blocks) at a time.
// Measurements and the alternatives tried: docs/solver_performance.md.
#include <cmath>

#include "estimator/ba/dense_cholesky.hpp"
#include "estimator/ba/schur_kernels.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/ba/solver_internal.hpp"

namespace swba {

using internal::AddRank3;
using internal::AddRank3Group;
using internal::Clamp;
using internal::Mat63;
using internal::Off6;
using internal::PriorDelta;

void BaSolver::BuildReducedSystem(const BaProblem& p, double mu) noexcept {
  InitReducedSystem(p, mu);
  EliminateLandmarks(p, mu);
  AddRelativePoseBlocks(p);
  AddPosePriorBlocks(p);
}

void BaSolver::InitReducedSystem(const BaProblem& p, double mu) noexcept {
  // S = blockdiag(U_i + mu D_i) over the free poses, rhs = -g_p.
  const int n = 6 * n_blocks_;
  Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
  Eigen::Map<Eigen::VectorXd> rhs(rhs_, n);
  S.setZero();
  for (std::int32_t b = 0; b < n_blocks_; ++b) present_[b] = 0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    if (b < 0) continue;
    Mat6 Ud = U_[i];
    for (int d = 0; d < 6; ++d) {
      Ud(d, d) += mu * Clamp(U_[i](d, d), min_diagonal_, max_diagonal_);
    }
    S.block<6, 6>(6 * b, 6 * b) = Ud;
    rhs.segment<6>(6 * b) = -g_p_[i];
  }
}

void BaSolver::EliminateLandmarks(const BaProblem& p, double mu) noexcept {
  // Landmarks in the order of OrderLandmarks (by span): consecutive landmarks seen once by
  // every block of the same span [lo, hi] form a group of up to kGroup, whose Schur terms
  // go into S by one rank-3g update per block column (AddRank3Group). Others go alone.
  int group = 0, group_lo = -1, group_hi = -1;
  for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
    const std::uint32_t j = lm_order_[q];
    lm_ok_[j] = 0;
    dl_[j].setZero();
    LandmarkSpan sp;
    if (!GatherLandmarkBlocks(p, j, &sp)) continue;  // no observation used
    const int lo = sp.lo, hi = sp.hi;
    if (!InvertDampedLandmark(j, mu)) {  // left out of this step
      for (int b = lo; b <= hi; ++b) present_[b] = 0;
      continue;
    }
    if (hi < 0) continue;  // seen by fixed poses only
    // From here on present_ and wblock_ are read relative to lo.
    const int span = hi - lo + 1;
    const Eigen::Index ld = 6 * span;
    // A landmark whose W sums are in wsum_ cannot wait in a group (the next landmark
    // reuses wsum_), nor can one with gaps in its span.
    const bool groupable = !sp.twice && sp.blocks == span;
    if (group > 0 && (!groupable || lo != group_lo || hi != group_hi || group == kGroup)) {
      FlushGroup(group, group_lo, group_hi);
      group = 0;
    }
    double* ys = groupable ? group_y_ + 3 * group * ld : ys_;
    StackLandmarkY(j, lo, span, ys);
    if (groupable) {
      std::uint8_t* present = present_ + lo;
      const double** wblock = wblock_ + lo;
      for (int b = 0; b < span; ++b) {
        group_w_[static_cast<std::size_t>(b) * kGroup + static_cast<std::size_t>(group)] = wblock[b];
        present[b] = 0;
      }
      group_lo = lo;
      group_hi = hi;
      ++group;
      continue;
    }
    AddLandmarkSchur(lo, span);
  }
  if (group > 0) FlushGroup(group, group_lo, group_hi);
}

bool BaSolver::GatherLandmarkBlocks(const BaProblem& p, std::uint32_t j, LandmarkSpan* sp) noexcept {
  // One pass over the landmark's observations: its span [lo, hi] of pose blocks, and per
  // block of the span its W (a pose seeing the point twice sums its W, since sum_ab W_a
  // V^-1 W_b^T over observation pairs equals the same sum over blocks of the per-block
  // sums). present_ and wblock_ are indexed by block; the caller clears present_ again.
  // Locals: the stores into present_ and wblock_ below could alias p's arrays, which
  // would make the compiler reload them for every observation.
  const BaObservation* const observations = p.observations;
  const std::uint32_t* const landmark_begin = p.landmark_begin;
  const std::uint8_t* const used = obs_used_;
  const std::int32_t* const block_of = block_;
  std::uint8_t* const present_abs = present_;
  const double** const wblock_abs = wblock_;
  const std::uint32_t begin = landmark_begin[j], end = landmark_begin[j + 1];
  bool any = false, twice = false;
  int lo = n_blocks_, hi = -1, blocks = 0;
  for (std::uint32_t a = begin; a < end; ++a) {
    if (used[a] == 0) continue;
    any = true;
    const int b = block_of[observations[a].pose];
    if (b < 0) continue;
    lo = b < lo ? b : lo;
    hi = b > hi ? b : hi;
    if (present_abs[b] == 0) {
      present_abs[b] = 1;
      wblock_abs[b] = W_[a].data();
      ++blocks;
    } else {  // a second observation from this pose
      twice = true;
      Mat63& sum = wsum_[b];
      if (wblock_abs[b] != sum.data()) sum = Eigen::Map<const Mat63>(wblock_abs[b]);
      sum += W_[a];
      wblock_abs[b] = sum.data();
    }
  }
  sp->lo = lo;
  sp->hi = hi;
  sp->blocks = blocks;
  sp->twice = twice;
  return any;
}

bool BaSolver::InvertDampedLandmark(std::uint32_t j, double mu) noexcept {
  // (V_j + mu D_j)^-1 into V_inv_; false (lm_ok_ stays 0) if it is not positive definite
  // by its determinant, or not finite.
  Mat3 Vd = V_[j];
  for (int d = 0; d < 3; ++d) Vd(d, d) += mu * Clamp(V_[j](d, d), min_diagonal_, max_diagonal_);
  const double det = Vd.determinant();
  if (!(det > 0.0) || !std::isfinite(det)) return false;
  const Mat3 Vinv = Vd.inverse();
  V_inv_[j] = Vinv;
  lm_ok_[j] = 1;
  return true;
}

void BaSolver::StackLandmarkY(std::uint32_t j, int lo, int span, double* ys) noexcept {
  // Per block b of the span: Y_b = -W_b V^-1, stacked (6 span x 3, column-major) so that
  // the rows of consecutive blocks are contiguous like those of S, and rhs_b -= Y_b g_l.
  // Blocks of the span that do not see the point are never read.
  const Eigen::Index ld = 6 * span;
  Eigen::Map<Eigen::VectorXd> rhs(rhs_, 6 * n_blocks_);
  const std::uint8_t* present = present_ + lo;
  const double* const* wblock = wblock_ + lo;
  const Vec3 gl = g_l_[j];
  const Mat3 minus_Vinv = -V_inv_[j];
  for (int b = 0; b < span; ++b) {
    if (present[b] == 0) continue;
    Eigen::Map<const Mat63> Wb(wblock[b]);
    Eigen::Map<Mat63, 0, Eigen::OuterStride<>> Yb(ys + 6 * b, Eigen::OuterStride<>(ld));
    Yb.noalias() = Wb * minus_Vinv;
    rhs.segment<6>(6 * (lo + b)).noalias() -= Yb * gl;
  }
}

void BaSolver::AddLandmarkSchur(int lo, int span) noexcept {
  // The Schur terms of one landmark whose Y is in ys_, then present_ cleared.
  const int n = 6 * n_blocks_;
  const Eigen::Index ld = 6 * span;
  std::uint8_t* present = present_ + lo;
  const double* const* wblock = wblock_ + lo;
  // Runs of consecutive present blocks: no update covers a pose that does not see it.
  int num_runs = 0;
  for (int b = 0; b < span; ++b) {
    if (present[b] == 0) continue;
    if (num_runs > 0 && run_end_[num_runs - 1] == b - 1) {
      run_end_[num_runs - 1] = b;
    } else {
      run_begin_[num_runs] = b;
      run_end_[num_runs] = b;
      ++num_runs;
    }
  }
  // Lower block triangle, by block column c: S(b, c) += Y_b W_c^T for the blocks b >= c
  // of each run, which are contiguous rows of S's column-major storage. Two blocks (12
  // rows) at a time fill whole SIMD packets (6 rows would leave a half packet).
  for (int c = 0; c < span; ++c) {
    if (present[c] == 0) continue;
    const double* wc = wblock[c];
    double* scol = S_ + static_cast<Eigen::Index>(6 * (lo + c)) * n + 6 * lo;
    for (int r = 0; r < num_runs; ++r) {
      if (run_end_[r] < c) continue;
      const int e = run_end_[r];
      int b = run_begin_[r] > c ? run_begin_[r] : c;
      for (; b + 1 <= e; b += 2) AddRank3<12>(scol + 6 * b, n, ys_ + 6 * b, ld, wc, 6);
      if (b == e) AddRank3<6>(scol + 6 * b, n, ys_ + 6 * b, ld, wc, 6);
    }
  }
  for (int b = 0; b < span; ++b) present[b] = 0;
}

void BaSolver::AddRelativePoseBlocks(const BaProblem& p) noexcept {
  // The off-diagonal blocks J_a^T J_b of the relative-pose factors (lower triangle).
  const int n = 6 * n_blocks_;
  Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    const int ba = block_[f.a], bb = block_[f.b];
    if (ba < 0 || bb < 0) continue;
    if (ba < bb) {
      S.block<6, 6>(6 * bb, 6 * ba) += rel_cross_[k].transpose();
    } else if (bb < ba) {
      S.block<6, 6>(6 * ba, 6 * bb) += rel_cross_[k];
    } else {
      S.block<6, 6>(6 * ba, 6 * ba) += rel_cross_[k] + rel_cross_[k].transpose();
    }
  }
}

void BaSolver::AddPosePriorBlocks(const BaProblem& p) noexcept {
  // The prior's off-diagonal blocks J_k^T H_kl J_l (lower triangle; the diagonal ones are
  // in U from Linearize).
  const PosePriorView& pr = p.prior;
  if (pr.num_poses == 0) return;
  const int n = 6 * n_blocks_;
  Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
  const int m = static_cast<int>(6 * pr.num_poses);
  Eigen::Map<const Eigen::MatrixXd> H(pr.H, m, m);
  for (std::uint32_t k = 0; k < pr.num_poses; ++k) {
    const int bk = block_[pr.pose_index[k]];
    if (bk < 0) continue;
    const Mat6 Jk = SE3::LeftJacobianInverse(PriorDelta(pr, p.poses, k));
    for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
      const int bl = block_[pr.pose_index[l]];
      if (bl < 0 || l == k || bl > bk) continue;
      const Mat6 Jl = SE3::LeftJacobianInverse(PriorDelta(pr, p.poses, l));
      S.block<6, 6>(6 * bk, 6 * bl) += Jk.transpose() * H.block<6, 6>(Off6(k), Off6(l)) * Jl;
    }
  }
}

void BaSolver::FlushGroup(int g, int lo, int hi) noexcept {
  // The group's Y_l are the 3-column groups of group_y_ (ld x 3g); group_w_ holds, per
  // block of the span, the W of each member. Lower block triangle by block column c, as
  // for a single landmark, with every block b >= c of the span present.
  const Eigen::Index n = 6 * n_blocks_;
  const int span = hi - lo + 1;
  const Eigen::Index ld = 6 * span;
  for (int c = 0; c < span; ++c) {
    const double* const* wc = group_w_ + static_cast<std::size_t>(c) * kGroup;
    double* scol = S_ + static_cast<Eigen::Index>(6 * (lo + c)) * n + 6 * lo;
    int b = c;
    for (; b + 1 < span; b += 2) AddRank3Group<12>(scol + 6 * b, n, group_y_ + 6 * b, ld, g, wc);
    if (b + 1 == span) AddRank3Group<6>(scol + 6 * b, n, group_y_ + 6 * b, ld, g, wc);
  }
}

void BaSolver::OrderLandmarks(const BaProblem& p) noexcept {
  // Counting sort of the landmarks by the span [lo, hi] of the free pose blocks that see
  // them (at this linearization), hi first and then, stably, lo: landmarks of the same
  // span become neighbours for the groups of BuildReducedSystem. Landmarks seen by no free
  // pose go last. Only the speed depends on this order, not the result's correctness.
  const std::uint32_t buckets = static_cast<std::uint32_t>(n_blocks_) + 2;
  auto span_of = [&](std::uint32_t j, int* lo, int* hi) {
    *lo = n_blocks_;
    *hi = -1;
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      if (obs_used_[a] == 0) continue;
      const int b = block_[p.observations[a].pose];
      if (b < 0) continue;
      *lo = b < *lo ? b : *lo;
      *hi = b > *hi ? b : *hi;
    }
  };
  for (int pass = 0; pass < 2; ++pass) {
    const std::uint32_t* in = pass == 0 ? nullptr : lm_tmp_;
    std::uint32_t* out = pass == 0 ? lm_tmp_ : lm_order_;
    for (std::uint32_t k = 0; k <= buckets; ++k) lm_count_[k] = 0;
    for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
      const std::uint32_t j = in == nullptr ? q : in[q];
      int lo = 0, hi = 0;
      span_of(j, &lo, &hi);
      const std::uint32_t key = static_cast<std::uint32_t>(pass == 0 ? hi + 1 : lo);
      ++lm_count_[key + 1];
    }
    for (std::uint32_t k = 0; k < buckets; ++k) lm_count_[k + 1] += lm_count_[k];
    for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
      const std::uint32_t j = in == nullptr ? q : in[q];
      int lo = 0, hi = 0;
      span_of(j, &lo, &hi);
      const std::uint32_t key = static_cast<std::uint32_t>(pass == 0 ? hi + 1 : lo);
      out[lm_count_[key]++] = j;
    }
  }
}

bool BaSolver::SolveReducedSystem(const BaProblem& p) noexcept {
  const int n = 6 * n_blocks_;
  if (n > 0) {
    // In-place Cholesky of the lower triangle (dense_cholesky.hpp): no copy, no allocation.
    if (!CholeskyLowerInPlace(S_, n, n)) return false;
    CholeskySolveInPlace(S_, n, n, rhs_);
    if (!Eigen::Map<Eigen::VectorXd>(rhs_, n).allFinite()) return false;
  }
  Eigen::Map<Eigen::VectorXd> dx(rhs_, n);
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    dp_[i] = b < 0 ? Vec6::Zero() : Vec6(dx.segment<6>(6 * b));
  }
  // dl_j = (V_j + mu D_j)^-1 (-g_j - sum_a W_a^T dp_a). W_a^T dp is three dot products of
  // length 6; summed elementwise first (W_a .* [dp dp dp], 18 lanes) and reduced once per
  // landmark, it is 5 packet multiply-adds per observation instead of three reductions.
  // (16 + 2 lanes: an 18-element Eigen array would be vectorized 2 wide only.)
  using Array16 = Eigen::Array<double, 16, 1>;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    for (int c = 0; c < 3; ++c) dp3_[i].segment<6>(6 * c) = dp_[i].array();
  }
  const BaObservation* const observations = p.observations;
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (lm_ok_[j] == 0) continue;
    Array16 acc = Array16::Zero();
    Eigen::Array2d acc2 = Eigen::Array2d::Zero();
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      if (obs_used_[a] == 0) continue;
      const std::uint32_t pose = observations[a].pose;
      if (block_[pose] < 0) continue;  // W_ is not written for fixed poses
      const double* w = W_[a].data();
      acc += Eigen::Map<const Array16>(w) * dp3_[pose].head<16>();
      acc2 += Eigen::Map<const Eigen::Array2d>(w + 16) * dp3_[pose].tail<2>();
    }
    const Vec3 t(-g_l_[j](0) - acc.segment<6>(0).sum(), -g_l_[j](1) - acc.segment<6>(6).sum(),
                 -g_l_[j](2) - (acc.segment<4>(12).sum() + acc2.sum()));
    dl_[j] = V_inv_[j] * t;
    if (!dl_[j].allFinite()) return false;
  }
  return true;
}

}  // namespace swba
