#include "estimator/window/pose_tracker.hpp"

#include <cmath>
#include <limits>

namespace swba {

bool ReprojectionChi2(const StereoPinhole& cam, const SE3& T_cw, const Vec3& X, const Vec3& z,
                      bool stereo, double sigma_px, double* chi2) noexcept {
  Vec3 uvu;
  if (!cam.Project(T_cw * X, &uvu).ok()) return false;
  Vec3 r = (uvu - z) / sigma_px;
  if (!stereo) r(2) = 0.0;
  *chi2 = r.squaredNorm();
  return std::isfinite(*chi2);
}

namespace {

// Gross outliers are capped: an observation whose squared whitened error exceeds kGrossChi2
// (100 sigma), or whose landmark does not project (behind the camera), costs a constant and
// pulls nothing. Without the cap one track that slid onto another point next to the camera
// (errors of 2,800 px, growing as the camera passes it) dominated the Huber cost and held the
// pose back for frames; and a single landmark behind the camera made the tracker skip every
// iteration and decide the inliers at the motion-model prediction.
constexpr double kGrossChi2 = 1e4;

double Cost(const StereoPinhole& cam, const TrackingObservation* obs, std::uint32_t n,
            const SE3& T, const SE3& T_pred_inv, const Mat6& L, const PoseTrackerOptions& o,
            bool* valid) {
  double cost = 0.0;
  for (std::uint32_t k = 0; k < n; ++k) {
    double s = 0.0;
    if (!ReprojectionChi2(cam, T, obs[k].X, obs[k].z, obs[k].stereo, o.sigma_px, &s) || s > kGrossChi2) {
      s = kGrossChi2;
    }
    cost += 0.5 * o.loss.Evaluate(s);
  }
  cost += 0.5 * (L * (T * T_pred_inv).Log()).squaredNorm();
  *valid = std::isfinite(cost);
  return cost;
}

}  // namespace

PoseTrackerResult TrackPose(const StereoPinhole& cam, TrackingObservation* obs, std::uint32_t n,
                            const SE3& T_pred, const Mat6& L, const PoseTrackerOptions& o,
                            SE3* T_cw) noexcept {
  PoseTrackerResult res;
  const SE3 T_pred_inv = T_pred.Inverse();
  bool valid = false;
  double cost = Cost(cam, obs, n, *T_cw, T_pred_inv, L, o, &valid);
  if (!valid) {  // a non-finite cost at the start pose: start from the prediction instead
    *T_cw = T_pred;
    cost = Cost(cam, obs, n, *T_cw, T_pred_inv, L, o, &valid);
  }
  res.initial_cost = res.final_cost = cost;
  double lambda = 1e-4;
  for (int it = 0; valid && it < o.max_iterations; ++it) {
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    for (std::uint32_t k = 0; k < n; ++k) {
      Vec3 uvu;
      Mat36 J;
      if (!cam.ProjectWorld(*T_cw, obs[k].X, &uvu, &J).ok()) continue;
      Vec3 r = (uvu - obs[k].z) / o.sigma_px;
      J /= o.sigma_px;
      if (!obs[k].stereo) {
        r(2) = 0.0;
        J.row(2).setZero();
      }
      const double s = r.squaredNorm();
      if (s > kGrossChi2) continue;  // capped: constant cost, no pull
      double w = 1.0;
      o.loss.Evaluate(s, &w);
      H.noalias() += w * J.transpose() * J;
      g.noalias() += w * J.transpose() * r;
    }
    const Vec6 e = (*T_cw * T_pred_inv).Log();
    const Mat6 Jp = L * SE3::LeftJacobianInverse(e);
    H.noalias() += Jp.transpose() * Jp;
    g.noalias() += Jp.transpose() * (L * e);
    bool accepted = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      Mat6 A = H;
      for (int d = 0; d < 6; ++d) A(d, d) += lambda * std::fmax(H(d, d), 1e-6);
      const Vec6 delta = A.ldlt().solve(-g);
      if (!delta.allFinite()) {
        lambda *= 10.0;
        continue;
      }
      const SE3 T_new = SE3::Exp(delta) * *T_cw;
      bool ok = false;
      const double c = Cost(cam, obs, n, T_new, T_pred_inv, L, o, &ok);
      if (ok && c < cost) {
        *T_cw = T_new;
        const bool small = cost - c < 1e-9 * cost || delta.norm() < 1e-10;
        cost = c;
        lambda = std::fmax(lambda * 0.3, 1e-9);
        accepted = true;
        ++res.iterations;
        if (small) it = o.max_iterations;
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted) break;
  }
  res.final_cost = cost;
  // The gate, and the inliers' information at the solved pose (one projection each).
  for (std::uint32_t k = 0; k < n; ++k) {
    TrackingObservation& t = obs[k];
    Vec3 uvu;
    Mat36 J;
    t.inlier = false;
    t.chi2 = std::numeric_limits<double>::infinity();
    if (!cam.ProjectWorld(*T_cw, t.X, &uvu, &J).ok()) continue;
    Vec3 r = (uvu - t.z) / o.sigma_px;
    if (!t.stereo) r(2) = 0.0;
    const double s = r.squaredNorm();
    if (!std::isfinite(s)) continue;
    t.chi2 = s;
    t.inlier = s <= (t.stereo ? o.chi2_stereo : o.chi2_mono);
    if (!t.inlier) continue;
    ++res.inliers;
    J /= o.sigma_px;
    if (!t.stereo) J.row(2).setZero();
    double w = 1.0;
    o.loss.Evaluate(s, &w);
    res.info_obs.noalias() += w * J.transpose() * J;
  }
  return res;
}

}  // namespace swba
