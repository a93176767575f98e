// The solver's cost of a state (see solver.hpp): the reprojection terms under the robust
// loss, the relative-pose factors, the marginalization prior and the camera-frame point
// priors. CostOf is the plain version (Cost, tests); CandidateCost is
// the one the LM loop judges a step by, on the SIMD lanes of the linearization.
#include <cmath>

#include "estimator/ba/lanes.hpp"
#include "estimator/ba/solver.hpp"
#include "estimator/ba/solver_internal.hpp"

namespace swba {

using internal::LaneInput;
using internal::LaneMask;
using internal::LaneResidual;
using internal::Lanes;
using internal::LossLanes;
using internal::Off6;
using internal::PriorDelta;
using internal::ResidualLanes;

namespace {

// Reprojection residual of one observation, kRows = 3 (stereo) or 2 (mono) (CostOf only;
// the solver's own loops use the lane versions of lanes.hpp).
// Rows beyond kRows are zero so the stereo and mono paths share one 3-row storage.
template <int kRows>
struct Reprojection {
  static bool Residual(const StereoPinhole& c, const Vec3& p_c, const Vec3& z, double inv_sigma,
                       Vec3* r) {
    if (!(p_c.z() > StereoPinhole::kMinDepth)) return false;
    const double iz = 1.0 / p_c.z();
    (*r)(0) = (c.fx * p_c.x() * iz + c.cx - z(0)) * inv_sigma;
    (*r)(1) = (c.fy * p_c.y() * iz + c.cy - z(1)) * inv_sigma;
    (*r)(2) = kRows == 3 ? (c.fx * (p_c.x() - c.baseline) * iz + c.cx - z(2)) * inv_sigma : 0.0;
    return true;
  }
};

}  // namespace

bool BaSolver::CostOf(const BaProblem& p, const SE3* poses, const Vec3* landmarks,
                      const std::uint8_t* use, double* cost_out) noexcept {
  for (std::uint32_t i = 0; i < p.num_poses; ++i) R_[i] = poses[i].rotation().Matrix();
  const double inv_sigma = 1.0 / p.sigma_px;
  double cost = 0.0;
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& o = p.observations[a];
    if (!o.active || (use != nullptr && use[a] == 0)) continue;
    const Vec3 p_c = R_[o.pose] * landmarks[o.landmark] + poses[o.pose].translation();
    Vec3 r;
    const bool ok = o.stereo ? Reprojection<3>::Residual(p.camera, p_c, o.z, inv_sigma, &r)
                             : Reprojection<2>::Residual(p.camera, p_c, o.z, inv_sigma, &r);
    if (!ok) {
      if (use != nullptr) return false;
      continue;
    }
    cost += 0.5 * p.loss.Evaluate(r.squaredNorm());
  }
  cost += PoseFactorCost(p, poses) + PointPriorCost(p, poses, landmarks);
  *cost_out = cost;
  return std::isfinite(cost);
}

bool BaSolver::CandidateCost(const BaProblem& p, const SE3* poses, const Vec3* landmarks,
                             double* cost_out) noexcept {
  // As CostOf with the mask obs_used_, pose by pose on lanes (the slots of OrderByPose).
  const double inv_sigma = 1.0 / p.sigma_px;
  const double fx = p.camera.fx, fy = p.camera.fy, cx = p.camera.cx, cy = p.camera.cy;
  const double baseline = p.camera.baseline;
  double cost = 0.0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const Mat3 R = poses[i].rotation().Matrix();
    const Vec3& t = poses[i].translation();
    for (std::uint32_t s0 = slot_begin_[i]; s0 < slot_begin_[i + 1]; s0 += kLanes) {
      LaneInput in[kLanes];
      for (std::uint32_t l = 0; l < kLanes; ++l) {
        const std::uint32_t a = slot_obs_[s0 + l];
        if (a == kNoObservation || obs_used_[a] == 0) continue;  // zero input
        const BaObservation& o = p.observations[a];
        const Vec3& X = landmarks[slot_landmark_[s0 + l]];
        in[l] = LaneInput{X(0), X(1), X(2), o.z(0), o.z(1), o.z(2), o.stereo ? 1.0 : 0.0, 1.0};
      }
      LaneResidual res;
      ResidualLanes(R, t, in, fx, fy, cx, cy, baseline, inv_sigma, &res);
      // A used observation behind its camera makes the candidate invalid.
      const LaneMask behind = (res.active > 0.0) & ~res.valid;
      if ((behind[0] | behind[1] | behind[2] | behind[3]) != 0) return false;
      Lanes rho, w;
      LossLanes(p.loss, res.sq, &rho, &w);
      rho = res.valid ? rho : 0.0;
      cost += 0.5 * rho[0];
      cost += 0.5 * rho[1];
      cost += 0.5 * rho[2];
      cost += 0.5 * rho[3];
    }
  }
  cost += PoseFactorCost(p, poses) + PointPriorCost(p, poses, landmarks);
  *cost_out = cost;
  return std::isfinite(cost);
}

double BaSolver::PointPriorCost(const BaProblem& p, const SE3* poses, const Vec3* landmarks) const noexcept {
  double cost = 0.0;
  if (p.point_prior != nullptr) {
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
      const CameraPointPrior& cp = p.point_prior[j];
      if (cp.active) cost += cp.Cost(poses[cp.pose] * landmarks[j]);
    }
  }
  return cost;
}

double BaSolver::PoseFactorCost(const BaProblem& p, const SE3* poses) const noexcept {
  double cost = 0.0;
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    cost += 0.5 * f.Evaluate(poses[f.a], poses[f.b]).squaredNorm();
  }
  const PosePriorView& pr = p.prior;
  if (pr.num_poses > 0) {
    const int n = static_cast<int>(6 * pr.num_poses);
    Eigen::Map<const Eigen::MatrixXd> H(pr.H, n, n);
    Eigen::Map<const Eigen::VectorXd> b(pr.b, n);
    double quad = 0.0, lin = 0.0;
    for (std::uint32_t k = 0; k < pr.num_poses; ++k) {
      const Vec6 dk = PriorDelta(pr, poses, k);
      lin += b.segment<6>(Off6(k)).dot(dk);
      for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
        quad += dk.dot(H.block<6, 6>(Off6(k), Off6(l)) * PriorDelta(pr, poses, l));
      }
    }
    cost += 0.5 * quad + lin;
  }
  return cost;
}

bool BaSolver::Cost(const BaProblem& p, double* cost) noexcept {
  return CostOf(p, p.poses, p.landmarks, nullptr, cost);
}

}  // namespace swba
