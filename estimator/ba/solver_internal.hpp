// Small helpers shared by the solver's translation units (solver.cpp, cost.cpp,
// linearize.cpp, reduced_system.cpp); solver internals, not part of the estimator's API.
#pragma once

#include <cstdint>

#include "estimator/ba/problem.hpp"

namespace swba::internal {

// Eigen::Index is 32-bit on armhf: block offsets from uint32 counters go through this.
inline Eigen::Index Off6(std::uint32_t k) { return 6 * static_cast<Eigen::Index>(k); }
using Mat63 = Eigen::Matrix<double, 6, 3>;

// The LM diagonal D = diag(J^T J), clamped to [SolverOptions::min_diagonal, max_diagonal].
inline double Clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
// The prior's tangent-space offset of its k-th pose: dx_k = Log(T_k T0_k^-1).
inline Vec6 PriorDelta(const PosePriorView& pr, const SE3* poses, std::uint32_t k) {
  return (poses[pr.pose_index[k]] * pr.linearization_point[k].Inverse()).Log();
}

}  // namespace swba::internal
