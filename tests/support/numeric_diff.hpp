// Central finite differences for Jacobian checks.
#pragma once

#include <Eigen/Core>

namespace swba::test {

// J(:, k) = (f(x + h e_k) - f(x - h e_k)) / 2h for a function of an Rn perturbation.
template <int M, int N, typename F>
Eigen::Matrix<double, M, N> NumericJacobian(F&& f, double h = 1e-6) {
  Eigen::Matrix<double, M, N> J;
  for (int k = 0; k < N; ++k) {
    Eigen::Matrix<double, N, 1> d = Eigen::Matrix<double, N, 1>::Zero();
    d(k) = h;
    const Eigen::Matrix<double, M, 1> fp = f(d);
    const Eigen::Matrix<double, M, 1> fm = f(-d);
    J.col(k) = (fp - fm) / (2.0 * h);
  }
  return J;
}

// Relative error ||A - B|| / max(1, ||B||).
template <typename A, typename B>
double RelErr(const A& a, const B& b) {
  const double n = b.norm();
  return (a - b).norm() / (n > 1.0 ? n : 1.0);
}

}  // namespace swba::test
