// Dense Cholesky factorisation and solve, in place, for the reduced camera system.
//
// The reduced camera system is small (6n x 6n with n <= kMaxKeyframes free poses: 54 x 54
// in the benchmark's N=10 window, 174 x 174 at N=30), and it is factored once per LM
// iteration. Eigen's LLT goes through its blocked path and general matrix-product kernels
// even at this size (packing, panel calls); at 54 x 54 that cost about as much as the
// arithmetic of the whole factorisation (docs/solver_performance.md). This is the plain
// left-looking column algorithm instead, with the column update held in SIMD registers:
//
//   for each column j:  A(j:n, j) -= sum_{k<j} L(j, k) L(j:n, k)      (n^3/6 multiply-adds)
//                       L(j, j) = sqrt(A(j, j)),  L(j+1:n, j) = A(j+1:n, j) / L(j, j)
//
// Column-major storage with leading dimension lda; only the lower triangle is read or
// written by the result (the upper one may hold anything before and after). No allocation.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace swba {

// Overwrites the lower triangle of the SPD matrix A with L, A = L L^T. False when a pivot
// is not positive and finite (A is then partly overwritten and must be rebuilt).
inline bool CholeskyLowerInPlace(double* a, Eigen::Index n, Eigen::Index lda) noexcept {
  namespace ei = Eigen::internal;
  using Packet = ei::packet_traits<double>::type;
  constexpr Eigen::Index kP = static_cast<Eigen::Index>(sizeof(Packet) / sizeof(double));
  using Half = ei::packet_traits<double>::half;
  constexpr Eigen::Index kH = static_cast<Eigen::Index>(sizeof(Half) / sizeof(double));
  for (Eigen::Index j = 0; j < n; ++j) {
    double* cj = a + j * lda;
    // Row j of L so far: L(j, k) = a[j + k lda], k < j. The rows start at j rounded down
    // to a packet: the few rows above j are upper-triangle entries, computed and never
    // read (they only ever combine with other upper entries), so that every column is
    // whole packets and at most one half packet (n is a multiple of 6 here, not of 4).
    Eigen::Index r = j - j % kP;
    // Four packets of column j at a time stay in registers across the k loop: one load of
    // L(r:r+4P, k) and one broadcast per four multiply-adds.
    for (; r + 4 * kP <= n; r += 4 * kP) {
      Packet c0 = ei::ploadu<Packet>(cj + r), c1 = ei::ploadu<Packet>(cj + r + kP);
      Packet c2 = ei::ploadu<Packet>(cj + r + 2 * kP), c3 = ei::ploadu<Packet>(cj + r + 3 * kP);
      for (Eigen::Index k = 0; k < j; ++k) {
        const double* ck = a + k * lda + r;
        const Packet l = ei::pset1<Packet>(-a[j + k * lda]);
        c0 = ei::pmadd(l, ei::ploadu<Packet>(ck), c0);
        c1 = ei::pmadd(l, ei::ploadu<Packet>(ck + kP), c1);
        c2 = ei::pmadd(l, ei::ploadu<Packet>(ck + 2 * kP), c2);
        c3 = ei::pmadd(l, ei::ploadu<Packet>(ck + 3 * kP), c3);
      }
      ei::pstoreu(cj + r, c0);
      ei::pstoreu(cj + r + kP, c1);
      ei::pstoreu(cj + r + 2 * kP, c2);
      ei::pstoreu(cj + r + 3 * kP, c3);
    }
    for (; r + kP <= n; r += kP) {
      Packet c0 = ei::ploadu<Packet>(cj + r);
      for (Eigen::Index k = 0; k < j; ++k) {
        c0 = ei::pmadd(ei::pset1<Packet>(-a[j + k * lda]), ei::ploadu<Packet>(a + k * lda + r), c0);
      }
      ei::pstoreu(cj + r, c0);
    }
    if (kH < kP) {
      for (; r + kH <= n; r += kH) {
        Half c0 = ei::ploadu<Half>(cj + r);
        for (Eigen::Index k = 0; k < j; ++k) {
          c0 = ei::pmadd(ei::pset1<Half>(-a[j + k * lda]), ei::ploadu<Half>(a + k * lda + r), c0);
        }
        ei::pstoreu(cj + r, c0);
      }
    }
    for (; r < n; ++r) {
      double c = cj[r];
      for (Eigen::Index k = 0; k < j; ++k) c -= a[j + k * lda] * a[r + k * lda];
      cj[r] = c;
    }
    const double d = cj[j];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double s = std::sqrt(d);
    cj[j] = s;
    const double inv = 1.0 / s;
    for (Eigen::Index i = j + 1; i < n; ++i) cj[i] *= inv;
  }
  return true;
}

// Solves L L^T x = b in place (b becomes x) with the factor of CholeskyLowerInPlace.
inline void CholeskySolveInPlace(const double* l, Eigen::Index n, Eigen::Index lda, double* b) noexcept {
  using Vec = Eigen::Map<Eigen::VectorXd>;
  using ConstVec = Eigen::Map<const Eigen::VectorXd>;
  // L y = b, by columns: y_j = b_j / L(j, j), then b(j+1:n) -= y_j L(j+1:n, j).
  for (Eigen::Index j = 0; j < n; ++j) {
    const double* cj = l + j * lda;
    b[j] /= cj[j];
    const Eigen::Index m = n - j - 1;
    if (m > 0) Vec(b + j + 1, m).noalias() -= b[j] * ConstVec(cj + j + 1, m);
  }
  // L^T x = y, by columns of L (rows of L^T): x_j = (y_j - L(j+1:n, j) . x(j+1:n)) / L(j, j).
  for (Eigen::Index j = n - 1; j >= 0; --j) {
    const double* cj = l + j * lda;
    const Eigen::Index m = n - j - 1;
    double s = b[j];
    if (m > 0) s -= ConstVec(cj + j + 1, m).dot(ConstVec(b + j + 1, m));
    b[j] = s / cj[j];
  }
}

}  // namespace swba
