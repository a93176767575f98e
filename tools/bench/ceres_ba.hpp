// The same stereo BA problem in Ceres (benchmarks only, host only): identical residuals,
// analytic Jacobians, identical left-perturbation pose update, so both solvers walk the
// same cost surface.
#pragma once

#include <ceres/ceres.h>

#include <vector>

#include "synthetic_ba.hpp"

namespace swba::bench {

// Pose parameter block: [qx qy qz qw tx ty tz] of T_cw. Tangent: delta = [rho; phi], applied
// on the left, T <- Exp(delta) T, exactly as swba. The cost function reports its Jacobian
// directly in tangent coordinates (first 6 columns) and PlusJacobian is [I; 0], so the
// product Ceres forms is the tangent Jacobian (the VINS-Mono idiom).
class LeftSe3Manifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

class StereoReprojectionCost final : public ceres::SizedCostFunction<3, 7, 3> {
 public:
  StereoReprojectionCost(const StereoPinhole& cam, const Vec3& z) : cam_(cam), z_(z) {}
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  StereoPinhole cam_;
  Vec3 z_;
};

struct CeresProblem {
  std::vector<double> poses;      // 7 per pose
  std::vector<double> landmarks;  // 3 per landmark
  ceres::Problem problem;
  std::vector<double> poses0, landmarks0;

  CeresProblem(const synth::Problem& p, double huber);  // huber <= 0: no loss
  void Reset();
  double Cost();
  void CopyOut(synth::Problem* p) const;
};

}  // namespace swba::bench
