// Dense Schur-complement marginalization of the leading block of a Gaussian (H, b):
//
//   [H_mm H_mr] [dx_m]    [b_m]          H_p = H_rr - H_rm H_mm^+ H_mr
//   [H_rm H_rr] [dx_r] = -[b_r]   -->    b_p = b_r  - H_rm H_mm^+ b_m
//
// H_mm^+ is the pseudo-inverse (eigenvalues below 1e-9 of the largest are treated as
// zero): a weakly observed leaving keyframe must not inject numerical noise. The result is
// symmetrized and, if rounding left negative eigenvalues, projected back onto the PSD cone;
// b_p loses its part along the directions H_p does not observe (eigenvalues at or below 1e-9
// of the largest), so the prior's cost is bounded below (VINS-Fusion rebuilds J and r from
// the same eigendecomposition).
// In the linear-Gaussian case this is exact: solving (H_p, b_p) gives the same dx_r as
// solving the full system (tests/test_marginalization.cpp).
#pragma once

#include <cstdint>

namespace swba {

struct MarginalizeResult {
  bool psd_repaired = false;  // negative eigenvalues were clamped to zero
  bool b_projected = false;   // b's part along unobserved directions (eigenvalue <= 1e-9 max) was removed
  double min_eigenvalue = 0.0;  // of the symmetrized prior before any repair
};

// H: n x n column-major (read), b: n. Marginalizes the first m (0..6) variables and writes
// the (n - m) prior into H_p, b_p (column-major). n - m <= 6 * kMaxKeyframes.
MarginalizeResult MarginalizeLeading(const double* H, const double* b, int n, int m, double* H_p,
                                     double* b_p) noexcept;

// Eliminates one point (3 variables) from a dense system over poses whose blocks already hold
// the point's pose terms: H -= W_a V^+ W_c', b -= W_a V^+ g for the m poses pose_index[0..m)
// that observe it. W[a] (6x3, column-major) couples pose a with the point, V (3x3) and g (3)
// are the point's information and gradient. V^+ is the pseudo-inverse with the same relative
// tolerance as above: a point seen once by a mono view (rank 2) gives its poses no
// information along the ray, instead of all of it. H: n x n column-major, b: n. Returns the
// rank of V used (0 when V is not finite: then nothing is subtracted).
int EliminatePoint(const double* V, const double* g, const double* const* W, const int* pose_index, int m, int n,
                   double* H, double* b) noexcept;

}  // namespace swba
