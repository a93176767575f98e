// Robust losses rho(s) on the squared residual norm s = |r|^2 (r whitened to pixels / sigma).
// The cost of one residual is 0.5 * rho(s), as in Ceres, so the costs printed by swba and
// Ceres on the same problem are directly comparable.
//   none:   rho(s) = s
//   Huber:  rho(s) = s                       for s <= d^2
//                  = 2 d sqrt(s) - d^2       otherwise
//   Cauchy: rho(s) = d^2 log(1 + s / d^2)
// The solver uses rho'(s) as an IRLS weight on J and r (Gauss-Newton on the reweighted
// problem); acceptance is always judged on the true robust cost.
#pragma once

#include <cmath>
#include <cstdint>

namespace swba {

enum class LossType : std::uint8_t { kNone, kHuber, kCauchy };

struct RobustLoss {
  LossType type = LossType::kNone;
  double scale = 1.0;  // d [whitened units, i.e. pixels at sigma 1 px]

  // rho(s); *weight (if given) = rho'(s).
  double Evaluate(double s, double* weight = nullptr) const noexcept {
    switch (type) {
      case LossType::kNone:
        if (weight) *weight = 1.0;
        return s;
      case LossType::kHuber: {
        const double d2 = scale * scale;
        if (s <= d2) {
          if (weight) *weight = 1.0;
          return s;
        }
        const double r = std::sqrt(s);
        if (weight) *weight = scale / r;
        return 2.0 * scale * r - d2;
      }
      case LossType::kCauchy: {
        const double d2 = scale * scale;
        const double t = 1.0 + s / d2;
        if (weight) *weight = 1.0 / t;
        return d2 * std::log(t);
      }
    }
    if (weight) *weight = 1.0;
    return s;
  }
};

}  // namespace swba
