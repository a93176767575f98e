// Error-state interpolation for the multigrid bundle adjustment (docs/multigrid.md).
//
// A level's nodes (cameras, or the controls of a finer level) form a sequence in time. The
// controls of the next coarser level are every k-th node plus the last one. Node i between
// controls c_s <= i <= c_{s+1} takes the correction
//
//   delta_i = (1 - a_i) xi_s + a_i xi_{s+1},   a_i = (t_i - t_{c_s}) / (t_{c_{s+1}} - t_{c_s}),
//
// a linear blend of the two controls' 6-vectors in the tangent space se(3) (xi = [rho; phi],
// left perturbation T_i <- Exp(delta_i) T_i0). The prolongation operator P is this blend:
// each row has at most two entries, (1 - a_i) I_6 and a_i I_6; a control's row is I_6.
//
// Jacobian of a residual r(T_i) with respect to the control corrections, by the chain rule
// through Exp and the blend (Exp(delta + d) ~= Exp(J_l(delta) d) Exp(delta), Barfoot 7.85):
//
//   dr/dxi_s     = (dr/dT_i) J_l(delta_i) (1 - a_i),
//   dr/dxi_{s+1} = (dr/dT_i) J_l(delta_i) a_i,
//
// where dr/dT_i is the residual's Jacobian under a left perturbation of the corrected pose
// T_i = Exp(delta_i) T_i0. At delta_i = 0 (every linearization of the solver) J_l = I and the
// coarse Jacobian is the fine one scaled by the interpolation weights, which makes the coarse
// Gauss-Newton operator the Galerkin product P^T H P.
#pragma once

#include <cstdint>
#include <vector>

#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba::mg {

// One row of P: node i's correction is w0 xi_{c0} + w1 xi_{c1} (c1 == c0, w1 == 0 at a control).
struct InterpRow {
  std::uint32_t c0 = 0, c1 = 0;  // control indices (into the coarser level's nodes)
  double w0 = 1.0, w1 = 0.0;
};

// Controls every k-th of n nodes and the last; `times` are the nodes' timestamps [s],
// strictly increasing. Fills `controls` (node index of each control) and `rows` (n rows).
inline void BuildInterpolation(const std::vector<double>& times, int k, std::vector<std::uint32_t>* controls,
                               std::vector<InterpRow>* rows) {
  const std::uint32_t n = static_cast<std::uint32_t>(times.size());
  controls->clear();
  for (std::uint32_t i = 0; i < n; i += static_cast<std::uint32_t>(k)) controls->push_back(i);
  if (n > 0 && controls->back() != n - 1) controls->push_back(n - 1);
  rows->assign(n, InterpRow{});
  for (std::uint32_t s = 0; s + 1 < controls->size(); ++s) {
    const std::uint32_t a = (*controls)[s], b = (*controls)[s + 1];
    const double span = times[b] - times[a];
    for (std::uint32_t i = a; i < b; ++i) {
      InterpRow r;
      r.c0 = s;
      r.c1 = s + 1;
      r.w1 = (times[i] - times[a]) / span;
      r.w0 = 1.0 - r.w1;
      if (i == a) r = InterpRow{s, s, 1.0, 0.0};
      (*rows)[i] = r;
    }
  }
  if (n > 0) {
    const std::uint32_t last = static_cast<std::uint32_t>(controls->size() - 1);
    (*rows)[n - 1] = InterpRow{last, last, 1.0, 0.0};
  }
}

inline Vec6 InterpolateCorrection(const InterpRow& r, const Vec6& xi0, const Vec6& xi1) noexcept {
  return r.w0 * xi0 + r.w1 * xi1;
}

// Whitened stereo reprojection residual of X seen by the corrected pose Exp(delta) T0, and
// optionally its analytic Jacobians with respect to the two control corrections (above).
// False when the point is behind the camera.
inline bool InterpolatedResidual(const StereoPinhole& cam, const SE3& T0, const InterpRow& row,
                                 const Vec6& xi0, const Vec6& xi1, const Vec3& X, const Vec3& z,
                                 double sigma_px, Vec3* r, Mat36* J0 = nullptr, Mat36* J1 = nullptr) noexcept {
  const Vec6 delta = InterpolateCorrection(row, xi0, xi1);
  const SE3 T = SE3::Exp(delta) * T0;
  Vec3 uvu;
  Mat36 Jp;
  if (!cam.ProjectWorld(T, X, &uvu, &Jp).ok()) return false;
  *r = (uvu - z) / sigma_px;
  if (J0 != nullptr || J1 != nullptr) {
    const Mat36 Jd = Jp * SE3::LeftJacobian(delta) / sigma_px;
    if (J0 != nullptr) *J0 = row.w0 * Jd;
    if (J1 != nullptr) *J1 = row.w1 * Jd;
  }
  return true;
}

}  // namespace swba::mg
