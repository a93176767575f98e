// The solver's linearization (see solver.hpp, docs/estimator.md): residuals, robust
// weights and the blocks U, g_p, V, g_l, W of the normal equations at the current state,
// reprojections on the SIMD lanes of lanes.hpp, then the priors and relative-pose factors.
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
using internal::PoseLanes;
using internal::PriorDelta;
using internal::ResidualLanes;
using internal::SqrtLanes;
using internal::StoreTransposed;

namespace {

// The products of kLanes observations' Jacobians that every block is made of (Linearize):
// M = J^T J (M01 = 0), j = J^T r_w and B = M R, with r_w and J the residual and the
// Jacobian d r / d p_c weighted by sqrt(rho').
struct LaneNormal {
  Lanes m00, m02, m11, m12, m22;
  Lanes j0, j1, j2;
  Lanes B[3][3];  // column c of B in B[c][0..2]
};

inline void NormalLanes(const LaneResidual& res, const Lanes& w, const Mat3& R, double fx,
                        double fy, double inv_sigma, LaneNormal* n) {
  const Lanes &iz = res.iz, &x = res.x, &y = res.y, &xr = res.xr, &stereo = res.stereo;
  Lanes sw;
  SqrtLanes(w, &sw);
  const Lanes rw0 = sw * res.r0, rw1 = sw * res.r1, rw2 = sw * res.r2;
  const Lanes scale = sw * inv_sigma;
  const Lanes ja = (scale * fx) * iz, jc = (scale * fy) * iz;
  const Lanes ja2 = stereo * ja;  // J(2,0); zero for mono
  const Lanes b0 = -ja * x, b1 = -jc * y, b2 = -ja2 * xr;
  n->m00 = ja * ja + ja2 * ja2;
  n->m02 = ja * b0 + ja2 * b2;
  n->m11 = jc * jc;
  n->m12 = jc * b1;
  n->m22 = b0 * b0 + b1 * b1 + b2 * b2;
  n->j0 = ja * rw0 + ja2 * rw2;
  n->j1 = jc * rw1;
  n->j2 = b0 * rw0 + b1 * rw1 + b2 * rw2;
  for (int c = 0; c < 3; ++c) {
    n->B[c][0] = n->m00 * R(0, c) + n->m02 * R(2, c);
    n->B[c][1] = n->m11 * R(1, c) + n->m12 * R(2, c);
    n->B[c][2] = n->m02 * R(0, c) + n->m12 * R(1, c) + n->m22 * R(2, c);
  }
}

// The landmark terms of kLanes observations: R^T B (upper triangle, h[0..5]) and R^T j
// (h[6..8]).
inline void LandmarkTermLanes(const Mat3& R, const LaneNormal& n, Lanes* h) {
  const Lanes(&B)[3][3] = n.B;
  h[0] = R(0, 0) * B[0][0] + R(1, 0) * B[0][1] + R(2, 0) * B[0][2];
  h[1] = R(0, 0) * B[1][0] + R(1, 0) * B[1][1] + R(2, 0) * B[1][2];
  h[2] = R(0, 0) * B[2][0] + R(1, 0) * B[2][1] + R(2, 0) * B[2][2];
  h[3] = R(0, 1) * B[1][0] + R(1, 1) * B[1][1] + R(2, 1) * B[1][2];
  h[4] = R(0, 1) * B[2][0] + R(1, 1) * B[2][1] + R(2, 1) * B[2][2];
  h[5] = R(0, 2) * B[2][0] + R(1, 2) * B[2][1] + R(2, 2) * B[2][2];
  h[6] = R(0, 0) * n.j0 + R(1, 0) * n.j1 + R(2, 0) * n.j2;
  h[7] = R(0, 1) * n.j0 + R(1, 1) * n.j1 + R(2, 1) * n.j2;
  h[8] = R(0, 2) * n.j0 + R(1, 2) * n.j1 + R(2, 2) * n.j2;
}

// W = [B; p_c x B] column by column, stored per observation (column-major 6x3).
inline void StoreWLanes(const LaneNormal& n, const LaneResidual& res, const std::uint32_t* obs,
                        Eigen::Matrix<double, 6, 3>* W) {
  const Lanes &px = res.px, &py = res.py, &pz = res.pz;
  Lanes Wl[18];
  for (int c = 0; c < 3; ++c) {
    Wl[6 * c + 0] = n.B[c][0];
    Wl[6 * c + 1] = n.B[c][1];
    Wl[6 * c + 2] = n.B[c][2];
    Wl[6 * c + 3] = py * n.B[c][2] - pz * n.B[c][1];
    Wl[6 * c + 4] = pz * n.B[c][0] - px * n.B[c][2];
    Wl[6 * c + 5] = px * n.B[c][1] - py * n.B[c][0];
  }
  StoreTransposed(Wl, obs, W);
}

// The pose's U and g_p summed per lane (PoseLanes).
inline void AccumulatePoseLanes(const LaneNormal& n, const LaneResidual& res, PoseLanes* acc) {
  const Lanes &px = res.px, &py = res.py, &pz = res.pz;
  const Lanes &m00 = n.m00, &m02 = n.m02, &m11 = n.m11, &m12 = n.m12, &m22 = n.m22;
  const Lanes &j0 = n.j0, &j1 = n.j1, &j2 = n.j2;
  // K = M hat(p_c)^T: column c is M (e_c x p_c), with
  //   e_0 x p = (0, -pz, py), e_1 x p = (pz, 0, -px), e_2 x p = (-py, px, 0).
  const Lanes k00 = m02 * py, k10 = m12 * py - m11 * pz, k20 = m22 * py - m12 * pz;
  const Lanes k01 = m00 * pz - m02 * px, k11 = -m12 * px, k21 = m02 * pz - m22 * px;
  const Lanes k02 = -m00 * py, k12 = m11 * px, k22 = m12 * px - m02 * py;
  Lanes* u = acc->u;
  u[0] += m00;
  u[1] += m02;
  u[2] += m11;
  u[3] += m12;
  u[4] += m22;
  u[5] += k00;
  u[6] += k10;
  u[7] += k20;
  u[8] += k01;
  u[9] += k11;
  u[10] += k21;
  u[11] += k02;
  u[12] += k12;
  u[13] += k22;
  // hat(p_c) K, upper triangle: (p x K(:, c))_r.
  u[14] += py * k20 - pz * k10;
  u[15] += py * k21 - pz * k11;
  u[16] += pz * k01 - px * k21;
  u[17] += py * k22 - pz * k12;
  u[18] += pz * k02 - px * k22;
  u[19] += px * k12 - py * k02;
  u[20] += j0;
  u[21] += j1;
  u[22] += j2;
  u[23] += py * j2 - pz * j1;
  u[24] += pz * j0 - px * j2;
  u[25] += px * j1 - py * j0;
}

// The lanes' sums reduced into the pose's U (symmetric) and g_p.
inline void ReducePoseLanes(const PoseLanes& acc, Mat6* U_out, Vec6* g_out) {
  double u[PoseLanes::kSums];
  for (int k = 0; k < PoseLanes::kSums; ++k) u[k] = (acc.u[k][0] + acc.u[k][1]) + (acc.u[k][2] + acc.u[k][3]);
  Mat6& U = *U_out;
  U(0, 0) = u[0];
  U(0, 2) = u[1];
  U(1, 1) = u[2];
  U(1, 2) = u[3];
  U(2, 2) = u[4];
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) U(r, 3 + c) = u[5 + 3 * c + r];
  U(3, 3) = u[14];
  U(3, 4) = u[15];
  U(4, 4) = u[16];
  U(3, 5) = u[17];
  U(4, 5) = u[18];
  U(5, 5) = u[19];
  U.triangularView<Eigen::StrictlyLower>() = U.transpose();
  for (int r = 0; r < 6; ++r) (*g_out)(r) = u[20 + r];
}

}  // namespace

// Per observation the Jacobians factor through the camera-frame point p_c:
//   r = pi(p_c) - z,  J_pc = d r / d p_c (sparse: rows [a 0 b0; 0 c b1; a 0 b2]),
//   E = J_pc R (landmark),  F = J_pc G with G = [I, -hat(p_c)] (pose, left perturbation).
// With M = J_pc^T J_pc (3x3) and j = J_pc^T r every block is a small product:
//   V += R^T M R,  g_l += R^T j,  W = F^T E = [M R; hat(p_c) M R],
//   U += [M, -M hat(p_c); hat(p_c) M, -hat(p_c) M hat(p_c)],  g_p += [j; p_c x j].
// The observations are taken pose by pose, kLanes at a time, one per SIMD lane: R and t
// are shared by the lanes, U and g_p are summed per lane and reduced once per pose, only
// the landmark terms V, g_l are scattered. Padding and skipped observations have weight 0.
bool BaSolver::Linearize(const BaProblem& p, double* cost_out) noexcept {
  ClearNormalEquations(p);
  double cost = 0.0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) cost = LinearizePoseObservations(p, i, cost);
  MirrorLandmarkBlocks(p);
  if (p.point_prior != nullptr) cost += LinearizePointPriors(p);
  cost = LinearizeRelativePoses(p, cost);
  cost = LinearizePosePrior(p, cost);
  *cost_out = cost;
  return std::isfinite(cost);
}

void BaSolver::ClearNormalEquations(const BaProblem& p) noexcept {
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    R_[i] = p.poses[i].rotation().Matrix();
    U_[i].setZero();
    g_p_[i].setZero();
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    V_[j].setZero();
    g_l_[j].setZero();
  }
  for (std::uint32_t a = 0; a < p.num_observations; ++a) obs_used_[a] = 0;
}

double BaSolver::LinearizePoseObservations(const BaProblem& p, std::uint32_t i,
                                           double cost) noexcept {
  const double inv_sigma = 1.0 / p.sigma_px;
  const double fx = p.camera.fx, fy = p.camera.fy, cx = p.camera.cx, cy = p.camera.cy;
  const double baseline = p.camera.baseline;
  const Mat3& R = R_[i];
  const Vec3& t = p.poses[i].translation();
  const bool free_pose = p.pose_fixed[i] == 0;
  PoseLanes acc;
  for (std::uint32_t s0 = slot_begin_[i]; s0 < slot_begin_[i + 1]; s0 += kLanes) {
    LaneInput in[kLanes];
    for (std::uint32_t l = 0; l < kLanes; ++l) {
      const std::uint32_t a = slot_obs_[s0 + l];
      if (a == kNoObservation || !p.observations[a].active) continue;  // zero input
      const BaObservation& o = p.observations[a];
      const Vec3& X = p.landmarks[slot_landmark_[s0 + l]];
      in[l] = LaneInput{X(0), X(1), X(2), o.z(0), o.z(1), o.z(2), o.stereo ? 1.0 : 0.0, 1.0};
    }
    LaneResidual res;
    ResidualLanes(R, t, in, fx, fy, cx, cy, baseline, inv_sigma, &res);
    Lanes rho, w;
    LossLanes(p.loss, res.sq, &rho, &w);
    rho = res.valid ? rho : 0.0;
    w = res.valid ? w : 0.0;
    cost += 0.5 * rho[0];
    cost += 0.5 * rho[1];
    cost += 0.5 * rho[2];
    cost += 0.5 * rho[3];
    LaneNormal n;
    NormalLanes(res, w, R, fx, fy, inv_sigma, &n);
    // V += R^T B (the upper triangle; MirrorLandmarkBlocks fills the lower one) and
    // g_l += R^T j, per lane into the lane's landmark.
    Lanes h[9];
    LandmarkTermLanes(R, n, h);
    for (std::uint32_t l = 0; l < kLanes; ++l) {
      const std::uint32_t a = slot_obs_[s0 + l];
      if (a == kNoObservation) continue;
      obs_used_[a] = res.valid[l] != 0 ? 1 : 0;
      if (obs_used_[a] == 0) continue;
      const std::uint32_t j = slot_landmark_[s0 + l];
      Mat3& V = V_[j];
      V(0, 0) += h[0][l];
      V(0, 1) += h[1][l];
      V(0, 2) += h[2][l];
      V(1, 1) += h[3][l];
      V(1, 2) += h[4][l];
      V(2, 2) += h[5][l];
      g_l_[j](0) += h[6][l];
      g_l_[j](1) += h[7][l];
      g_l_[j](2) += h[8][l];
    }
    if (!free_pose) continue;
    StoreWLanes(n, res, slot_obs_ + s0, W_);
    AccumulatePoseLanes(n, res, &acc);
  }
  if (free_pose) ReducePoseLanes(acc, &U_[i], &g_p_[i]);
  return cost;
}

void BaSolver::MirrorLandmarkBlocks(const BaProblem& p) noexcept {
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    Mat3& V = V_[j];
    V(1, 0) = V(0, 1);
    V(2, 0) = V(0, 2);
    V(2, 1) = V(1, 2);
  }
}

double BaSolver::LinearizeRelativePoses(const BaProblem& p, double cost) noexcept {
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    Mat6 Ja, Jb;
    const Vec6 r = f.Evaluate(p.poses[f.a], p.poses[f.b], &Ja, &Jb);
    cost += 0.5 * r.squaredNorm();
    if (p.pose_fixed[f.a] == 0) {
      U_[f.a].noalias() += Ja.transpose() * Ja;
      g_p_[f.a].noalias() += Ja.transpose() * r;
    }
    if (p.pose_fixed[f.b] == 0) {
      U_[f.b].noalias() += Jb.transpose() * Jb;
      g_p_[f.b].noalias() += Jb.transpose() * r;
    }
    rel_cross_[k].noalias() = Ja.transpose() * Jb;
  }
  return cost;
}

double BaSolver::LinearizePosePrior(const BaProblem& p, double cost) noexcept {
  const PosePriorView& pr = p.prior;
  if (pr.num_poses == 0) return cost;
  const int n = static_cast<int>(6 * pr.num_poses);
  Eigen::Map<const Eigen::MatrixXd> H(pr.H, n, n);
  Eigen::Map<const Eigen::VectorXd> b(pr.b, n);
  // dx_k = Log(T_k T0_k^-1); under T <- Exp(d) T it moves by Jl^-1(dx_k) d (PriorJacobian),
  // so the prior's gradient is J_k' (H dx + b)_k and its Gauss-Newton blocks J_k' H_kl J_l
  // (BuildReducedSystem adds the off-diagonal ones). At T0, J = I.
  double quad = 0.0, lin = 0.0;
  for (std::uint32_t k = 0; k < pr.num_poses; ++k) {
    const std::uint32_t pk = pr.pose_index[k];
    Vec6 grad = b.segment<6>(Off6(k));
    const Vec6 dk = PriorDelta(pr, p.poses, k);
    lin += b.segment<6>(Off6(k)).dot(dk);
    for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
      const Vec6 Hdl = H.block<6, 6>(Off6(k), Off6(l)) * PriorDelta(pr, p.poses, l);
      grad += Hdl;
      quad += dk.dot(Hdl);
    }
    if (p.pose_fixed[pk] == 0) {
      const Mat6 Jk = SE3::LeftJacobianInverse(dk);
      g_p_[pk] += Jk.transpose() * grad;
      U_[pk] += Jk.transpose() * H.block<6, 6>(Off6(k), Off6(k)) * Jk;
    }
  }
  cost += 0.5 * quad + lin;
  return cost;
}

double BaSolver::LinearizePointPriors(const BaProblem& p) noexcept {
  // A camera-frame point prior on (pose i, landmark j) is a function of p_c = R X + t only,
  // like a reprojection: with its Hessian H and gradient j = H d + b in p_c, and
  // dp_c/d(pose) = [I, -hat(p_c)] (left perturbation), dp_c/dX = R, it adds
  //   V_j += R^T H R,  g_l += R^T j,  W_a += [H R; hat(p_c) H R],
  //   U_i += [H, -H hat(p_c); hat(p_c) H, -hat(p_c) H hat(p_c)],  g_p += [j; p_c x j],
  // W_a being the block of j's observation a on pose i (the window keeps one there).
  double cost = 0.0;
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    const CameraPointPrior& cp = p.point_prior[j];
    if (!cp.active) continue;
    const std::uint32_t i = cp.pose;
    std::uint32_t a = kNoObservation;
    for (std::uint32_t k = p.landmark_begin[j]; k < p.landmark_begin[j + 1]; ++k) {
      if (p.observations[k].pose == i && p.observations[k].active) a = k;
    }
    const Vec3 p_c = p.poses[i] * p.landmarks[j];
    cost += cp.Cost(p_c);  // always, as PointPriorCost counts it
    // Its blocks live in the observation's W: skipped with it (behind the camera) this step.
    if (a == kNoObservation || obs_used_[a] == 0) continue;
    const Mat3 R = p.poses[i].rotation().Matrix();
    const Vec3 jv = cp.Gradient(p_c);
    const Mat3 HR = cp.H * R;
    V_[j].noalias() += R.transpose() * HR;
    g_l_[j].noalias() += R.transpose() * jv;
    if (p.pose_fixed[i] != 0) continue;
    const Mat3 P = Hat(p_c);
    W_[a].topRows<3>() += HR;
    W_[a].bottomRows<3>().noalias() += P * HR;
    Mat6& U = U_[i];
    const Mat3 HP = cp.H * P;
    U.topLeftCorner<3, 3>() += cp.H;
    U.topRightCorner<3, 3>() -= HP;
    U.bottomLeftCorner<3, 3>() -= HP.transpose();
    U.bottomRightCorner<3, 3>().noalias() -= P * HP;
    g_p_[i].head<3>() += jv;
    g_p_[i].tail<3>() += p_c.cross(jv);
  }
  return cost;
}

}  // namespace swba
