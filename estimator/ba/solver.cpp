// The Schur-complement Levenberg-Marquardt solver (see solver.hpp, docs/estimator.md).
//
// Normal equations of one LM iteration, poses p (free ones only) and landmarks l:
//
//   [ U + mu D_p      W     ] [dp]     [g_p]        U = sum F^T F     (6x6 per pose)
//   [ W^T        V + mu D_l ] [dl] = - [g_l]        V = sum E^T E     (3x3 per landmark)
//                                                  W = F^T E          (6x3 per observation)
//
// V is block diagonal, so landmarks are eliminated one 3x3 block at a time:
//
//   S = U + mu D_p - sum_j W_j (V_j + mu D_j)^-1 W_j^T       (dense 6n x 6n)
//   S dp = -g_p + sum_j W_j (V_j + mu D_j)^-1 g_j
//   dl_j = (V_j + mu D_j)^-1 (-g_j - W_j^T dp)
//
// For landmark j seen by poses a < b < ..., the only blocks it touches are S_ab:
//
//          a      b
//   a [ Y_a W_a^T  Y_a W_b^T ]      Y_a = W_aj (V_j + mu D_j)^-1   (6x3)
//   b [    .       Y_b W_b^T ]      upper triangle only; Cholesky reads Upper.
#include "estimator/ba/solver.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

namespace swba {

namespace {
// Eigen::Index is 32-bit on armhf: block offsets from uint32 counters go through this.
inline Eigen::Index Off6(std::uint32_t k) { return 6 * static_cast<Eigen::Index>(k); }
using Mat63 = Eigen::Matrix<double, 6, 3>;
using Mat33 = Eigen::Matrix<double, 3, 3>;
using RowJ = Eigen::Matrix<double, 3, 6>;

constexpr double kInf = std::numeric_limits<double>::infinity();

inline double Clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }


// Reprojection residual and Jacobians of one observation, kRows = 3 (stereo) or 2 (mono).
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
  // J = d r / d p_c scaled by `scale` (= sqrt(rho') / sigma).
  static void Jacobian(const StereoPinhole& c, const Vec3& p_c, double scale, Mat33* J) {
    const double iz = 1.0 / p_c.z();
    const double fxz = c.fx * iz * scale, fyz = c.fy * iz * scale;
    (*J) << fxz, 0.0, -fxz * p_c.x() * iz,  //
        0.0, fyz, -fyz * p_c.y() * iz,      //
        0.0, 0.0, 0.0;
    if (kRows == 3) {
      (*J)(2, 0) = fxz;
      (*J)(2, 2) = -fxz * (p_c.x() - c.baseline) * iz;
    }
  }
};

}  // namespace

const char* TerminationName(Termination t) noexcept {
  switch (t) {
    case Termination::kNotRun: return "not_run";
    case Termination::kConverged: return "converged";
    case Termination::kIterationCap: return "iteration_cap";
    case Termination::kDeadline: return "deadline";
    case Termination::kNumericalFailure: return "numerical_failure";
    case Termination::kNoProgress: return "no_progress";
  }
  return "unknown";
}

Status BaSolver::Init(const SolverCapacity& cap, Arena* arena) noexcept {
  cap_ = cap;
  const std::size_t np = cap.max_poses, nl = cap.max_landmarks, no = cap.max_observations;
  W_ = arena->Allocate<Mat63>(no);
  obs_used_ = arena->Allocate<std::uint8_t>(no);
  V_ = arena->Allocate<Mat3>(nl);
  g_l_ = arena->Allocate<Vec3>(nl);
  V_inv_ = arena->Allocate<Mat3>(nl);
  dl_ = arena->Allocate<Vec3>(nl);
  lm_ok_ = arena->Allocate<std::uint8_t>(nl);
  cand_landmarks_ = arena->Allocate<Vec3>(nl);
  U_ = arena->Allocate<Mat6>(np);
  g_p_ = arena->Allocate<Vec6>(np);
  block_ = arena->Allocate<std::int32_t>(np);
  dp_ = arena->Allocate<Vec6>(np);
  cand_poses_ = arena->Allocate<SE3>(np);
  R_ = arena->Allocate<Mat3>(np);
  rel_cross_ = arena->Allocate<Mat6>(cap.max_relative);
  S_ = arena->Allocate<double>(36 * np * np);
  rhs_ = arena->Allocate<double>(6 * np);
  SWBA_RETURN_IF_ERROR(arena->Check("BaSolver"));
  initialized_ = true;
  return Status::Ok();
}

std::size_t BaSolver::BytesNeeded(const SolverCapacity& cap) noexcept {
  Arena sizing = SizingArena();
  BaSolver s;
  (void)s.Init(cap, &sizing);
  return sizing.BytesNeeded();
}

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
      const Vec6 dk = (poses[pr.pose_index[k]] * pr.linearization_point[k].Inverse()).Log();
      lin += b.segment<6>(Off6(k)).dot(dk);
      for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
        const Vec6 dl = (poses[pr.pose_index[l]] * pr.linearization_point[l].Inverse()).Log();
        quad += dk.dot(H.block<6, 6>(Off6(k), Off6(l)) * dl);
      }
    }
    cost += 0.5 * quad + lin;
  }
  *cost_out = cost;
  return std::isfinite(cost);
}

bool BaSolver::Cost(const BaProblem& p, double* cost) noexcept {
  return CostOf(p, p.poses, p.landmarks, nullptr, cost);
}

bool BaSolver::Linearize(const BaProblem& p, double* cost_out) noexcept {
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    R_[i] = p.poses[i].rotation().Matrix();
    U_[i].setZero();
    g_p_[i].setZero();
  }
  const double inv_sigma = 1.0 / p.sigma_px;
  double cost = 0.0;
  // Per observation the Jacobians factor through the camera-frame point p_c:
  //   r = pi(p_c) - z,  J_pc = d r / d p_c (sparse: rows [a 0 b0; 0 c b1; a 0 b2]),
  //   E = J_pc R (landmark),  F = J_pc G with G = [I, -hat(p_c)] (pose, left perturbation).
  // With M = J_pc^T J_pc (3x3) and j = J_pc^T r every block is a small product:
  //   V += R^T M R,  g_l += R^T j,  W = F^T E = [M R; hat(p_c) M R],
  //   U += [M, -M hat(p_c); hat(p_c) M, -hat(p_c) M hat(p_c)],  g_p += [j; p_c x j].
  // This is ~170 multiply-adds per observation instead of ~300 for the dense products.
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    Mat3 V = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    const Vec3 X = p.landmarks[j];
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      const BaObservation& o = p.observations[a];
      obs_used_[a] = 0;
      if (!o.active) continue;
      const Mat3& R = R_[o.pose];
      const Vec3 p_c = R * X + p.poses[o.pose].translation();
      if (!(p_c.z() > StereoPinhole::kMinDepth)) continue;
      const double iz = 1.0 / p_c.z();
      const double x = p_c.x() * iz, y = p_c.y() * iz;
      Vec3 r;
      r(0) = (p.camera.fx * x + p.camera.cx - o.z(0)) * inv_sigma;
      r(1) = (p.camera.fy * y + p.camera.cy - o.z(1)) * inv_sigma;
      const double xr = (p_c.x() - p.camera.baseline) * iz;
      r(2) = o.stereo ? (p.camera.fx * xr + p.camera.cx - o.z(2)) * inv_sigma : 0.0;
      double w = 1.0;
      cost += 0.5 * p.loss.Evaluate(r.squaredNorm(), &w);
      const double sw = std::sqrt(w);
      const Vec3 rw = sw * r;
      const double scale = sw * inv_sigma;
      const double ja = scale * p.camera.fx * iz, jc = scale * p.camera.fy * iz;
      const double b0 = -ja * x, b1 = -jc * y, b2 = o.stereo ? -ja * xr : 0.0;
      const double ja2 = o.stereo ? ja : 0.0;  // J(2,0); zero for mono
      Mat3 M;
      M(0, 0) = ja * ja + ja2 * ja2;
      M(0, 1) = M(1, 0) = 0.0;
      M(0, 2) = M(2, 0) = ja * b0 + ja2 * b2;
      M(1, 1) = jc * jc;
      M(1, 2) = M(2, 1) = jc * b1;
      M(2, 2) = b0 * b0 + b1 * b1 + b2 * b2;
      const Vec3 jr(ja * rw(0) + ja2 * rw(2), jc * rw(1), b0 * rw(0) + b1 * rw(1) + b2 * rw(2));
      const Mat3 B = M * R;
      V.noalias() += R.transpose() * B;
      g.noalias() += R.transpose() * jr;
      if (p.pose_fixed[o.pose] == 0) {
        const Mat3 P = Hat(p_c);
        const Mat3 N = P * M;  // hat(p_c) M
        Mat6& U = U_[o.pose];
        U.topLeftCorner<3, 3>() += M;
        U.bottomLeftCorner<3, 3>() += N;
        U.topRightCorner<3, 3>() += N.transpose();
        U.bottomRightCorner<3, 3>().noalias() += P * N.transpose();
        g_p_[o.pose].head<3>() += jr;
        g_p_[o.pose].tail<3>() += p_c.cross(jr);
        W_[a].topRows<3>() = B;
        W_[a].bottomRows<3>().noalias() = P * B;
      }
      obs_used_[a] = 1;
    }
    V_[j] = V;
    g_l_[j] = g;
  }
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
  const PosePriorView& pr = p.prior;
  if (pr.num_poses > 0) {
    const int n = static_cast<int>(6 * pr.num_poses);
    Eigen::Map<const Eigen::MatrixXd> H(pr.H, n, n);
    Eigen::Map<const Eigen::VectorXd> b(pr.b, n);
    // dx of every prior pose; the prior's gradient is H dx + b (FEJ: Jacobian = I at T0).
    double quad = 0.0, lin = 0.0;
    for (std::uint32_t k = 0; k < pr.num_poses; ++k) {
      const std::uint32_t pk = pr.pose_index[k];
      Vec6 grad = b.segment<6>(Off6(k));
      const Vec6 dk = (p.poses[pk] * pr.linearization_point[k].Inverse()).Log();
      lin += b.segment<6>(Off6(k)).dot(dk);
      for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
        const Vec6 dl = (p.poses[pr.pose_index[l]] * pr.linearization_point[l].Inverse()).Log();
        const Vec6 Hdl = H.block<6, 6>(Off6(k), Off6(l)) * dl;
        grad += Hdl;
        quad += dk.dot(Hdl);
      }
      if (p.pose_fixed[pk] == 0) {
        g_p_[pk] += grad;
        U_[pk] += H.block<6, 6>(Off6(k), Off6(k));
      }
    }
    cost += 0.5 * quad + lin;
  }
  *cost_out = cost;
  return std::isfinite(cost);
}

void BaSolver::BuildReducedSystem(const BaProblem& p, double mu) noexcept {
  const int n = 6 * n_blocks_;
  Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
  Eigen::Map<Eigen::VectorXd> rhs(rhs_, n);
  S.setZero();
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    if (b < 0) continue;
    Mat6 Ud = U_[i];
    for (int d = 0; d < 6; ++d) {
      Ud(d, d) += mu * Clamp(U_[i](d, d), 1e-6, 1e32);
    }
    S.block<6, 6>(6 * b, 6 * b) = Ud;
    rhs.segment<6>(6 * b) = -g_p_[i];
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    const std::uint32_t begin = p.landmark_begin[j], end = p.landmark_begin[j + 1];
    lm_ok_[j] = 0;
    dl_[j].setZero();
    bool any = false;
    for (std::uint32_t a = begin; a < end; ++a) any = any || obs_used_[a] != 0;
    if (!any) continue;
    Mat3 Vd = V_[j];
    for (int d = 0; d < 3; ++d) Vd(d, d) += mu * Clamp(V_[j](d, d), 1e-6, 1e32);
    const double det = Vd.determinant();
    if (!(det > 0.0) || !std::isfinite(det)) continue;  // left out of this step
    const Mat3 Vinv = Vd.inverse();
    V_inv_[j] = Vinv;
    lm_ok_[j] = 1;
    for (std::uint32_t a = begin; a < end; ++a) {
      if (obs_used_[a] == 0) continue;
      const int ba = block_[p.observations[a].pose];
      if (ba < 0) continue;
      const Mat63 Y = W_[a] * Vinv;
      rhs.segment<6>(6 * ba).noalias() += Y * g_l_[j];
      S.block<6, 6>(6 * ba, 6 * ba).noalias() -= Y * W_[a].transpose();
      for (std::uint32_t c = a + 1; c < end; ++c) {
        if (obs_used_[c] == 0) continue;
        const int bc = block_[p.observations[c].pose];
        if (bc < 0) continue;
        if (bc > ba) {
          S.block<6, 6>(6 * ba, 6 * bc).noalias() -= Y * W_[c].transpose();
        } else {
          // Two observations of one landmark by one pose (or out of order): symmetric sum.
          const Mat6 B = Y * W_[c].transpose();
          if (bc == ba) {
            S.block<6, 6>(6 * ba, 6 * ba) -= B + B.transpose();
          } else {
            S.block<6, 6>(6 * bc, 6 * ba) -= B.transpose();
          }
        }
      }
    }
  }
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    const int ba = block_[f.a], bb = block_[f.b];
    if (ba < 0 || bb < 0) continue;
    if (ba < bb) {
      S.block<6, 6>(6 * ba, 6 * bb) += rel_cross_[k];
    } else if (bb < ba) {
      S.block<6, 6>(6 * bb, 6 * ba) += rel_cross_[k].transpose();
    } else {
      S.block<6, 6>(6 * ba, 6 * ba) += rel_cross_[k] + rel_cross_[k].transpose();
    }
  }
  const PosePriorView& pr = p.prior;
  if (pr.num_poses > 0) {
    const int m = static_cast<int>(6 * pr.num_poses);
    Eigen::Map<const Eigen::MatrixXd> H(pr.H, m, m);
    for (std::uint32_t k = 0; k < pr.num_poses; ++k) {
      const int bk = block_[pr.pose_index[k]];
      if (bk < 0) continue;
      for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
        const int bl = block_[pr.pose_index[l]];
        if (bl < 0 || l == k || bl < bk) continue;
        S.block<6, 6>(6 * bk, 6 * bl) += H.block<6, 6>(Off6(k), Off6(l));
      }
    }
  }
}

bool BaSolver::SolveReducedSystem(const BaProblem& p) noexcept {
  const int n = 6 * n_blocks_;
  if (n > 0) {
    Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
    Eigen::Map<Eigen::VectorXd> rhs(rhs_, n);
    // In-place Cholesky of the upper triangle: no copy, no allocation.
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Upper> llt(S);
    if (llt.info() != Eigen::Success) return false;
    llt.solveInPlace(rhs);
    if (!rhs.allFinite()) return false;
  }
  Eigen::Map<Eigen::VectorXd> dx(rhs_, n);
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    dp_[i] = b < 0 ? Vec6::Zero() : Vec6(dx.segment<6>(6 * b));
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (lm_ok_[j] == 0) continue;
    Vec3 t = -g_l_[j];
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      if (obs_used_[a] == 0) continue;
      const std::uint32_t pose = p.observations[a].pose;
      if (block_[pose] < 0) continue;
      t.noalias() -= W_[a].transpose() * dp_[pose];
    }
    dl_[j] = V_inv_[j] * t;
    if (!dl_[j].allFinite()) return false;
  }
  return true;
}

double BaSolver::ModelDecrease(const BaProblem& p, double mu) const noexcept {
  // With (H + mu D) d = -g:  L(0) - L(d) = -g.d - 0.5 d^T H d = 0.5 (mu d^T D d - g.d).
  double dDd = 0.0, gd = 0.0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    if (block_[i] < 0) continue;
    for (int d = 0; d < 6; ++d) dDd += Clamp(U_[i](d, d), 1e-6, 1e32) * dp_[i](d) * dp_[i](d);
    gd += g_p_[i].dot(dp_[i]);
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (lm_ok_[j] == 0) continue;
    for (int d = 0; d < 3; ++d) dDd += Clamp(V_[j](d, d), 1e-6, 1e32) * dl_[j](d) * dl_[j](d);
    gd += g_l_[j].dot(dl_[j]);
  }
  return 0.5 * (mu * dDd - gd);
}

bool BaSolver::StepSmall(const BaProblem& p, double tol) const noexcept {
  double step2 = 0.0, x2 = 0.0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    step2 += dp_[i].squaredNorm();
    x2 += p.poses[i].translation().squaredNorm();
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    step2 += dl_[j].squaredNorm();
    x2 += p.landmarks[j].squaredNorm();
  }
  return std::sqrt(step2) <= tol * (std::sqrt(x2) + tol);
}

double BaSolver::GradientMaxNorm(const BaProblem& p) const noexcept {
  double m = 0.0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    if (block_[i] >= 0) m = std::fmax(m, g_p_[i].cwiseAbs().maxCoeff());
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) m = std::fmax(m, g_l_[j].cwiseAbs().maxCoeff());
  return m;
}

Status BaSolver::AssignBlocks(const BaProblem& p) noexcept {
  if (!initialized_) return Status(StatusCode::kFailedPrecondition, "BaSolver::Init was not called");
  if (p.num_poses > cap_.max_poses || p.num_landmarks > cap_.max_landmarks ||
      p.num_observations > cap_.max_observations || p.num_relative > cap_.max_relative) {
    return Status(StatusCode::kCapacityExceeded, "problem larger than the solver's capacity");
  }
  // Gauge: stereo BA is defined up to a rigid motion; a fixed pose or a prior must pin it,
  // so that no rank deficiency reaches the Cholesky factorisation undetected.
  n_blocks_ = 0;
  bool any_fixed = false;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    if (p.pose_fixed[i] != 0) {
      block_[i] = -1;
      any_fixed = true;
    } else {
      block_[i] = n_blocks_++;
    }
  }
  if (!any_fixed && p.prior.num_poses == 0 && p.num_poses > 0) {
    return Status(StatusCode::kFailedPrecondition,
                  "gauge not fixed: hold a pose constant or give a prior");
  }
  return Status::Ok();
}

bool BaSolver::ComputeStep(BaProblem* problem, double mu) noexcept {
  if (!AssignBlocks(*problem).ok()) return false;
  double cost = 0.0;
  if (!Linearize(*problem, &cost)) return false;
  BuildReducedSystem(*problem, mu);
  return SolveReducedSystem(*problem);
}

SolverSummary BaSolver::Solve(BaProblem* problem, const SolverOptions& o) noexcept {
  SolverSummary sum;
  BaProblem& p = *problem;
  sum.status = AssignBlocks(p);
  if (!sum.status.ok()) {
    sum.termination = Termination::kNumericalFailure;
    return sum;
  }
  double cost = 0.0;
  if (!Linearize(p, &cost)) {
    sum.status = Status(StatusCode::kNumericalFailure, "initial cost is not finite");
    sum.termination = Termination::kNumericalFailure;
    return sum;
  }
  for (std::uint32_t a = 0; a < p.num_observations; ++a) sum.skipped_observations += obs_used_[a] == 0;
  sum.initial_cost = sum.final_cost = cost;
  double radius = o.initial_radius;
  double nu = 2.0;
  sum.termination = Termination::kIterationCap;
  while (sum.iterations < o.max_iterations) {
    if (DeadlinePassed(o)) {
      sum.termination = Termination::kDeadline;
      break;
    }
    if (GradientMaxNorm(p) <= o.gradient_tolerance) {
      sum.termination = Termination::kConverged;
      break;
    }
    const double mu = 1.0 / radius;
    BuildReducedSystem(p, mu);
    const bool solved = SolveReducedSystem(p);
    ++sum.iterations;
    if (!solved) {
      ++sum.cholesky_failures;
      radius /= nu;
      nu *= 2.0;
      if (radius < o.min_radius) {
        sum.termination = Termination::kNumericalFailure;
        break;
      }
      continue;
    }
    if (DeadlinePassed(o)) {
      sum.termination = Termination::kDeadline;
      break;
    }
    if (StepSmall(p, o.step_tolerance)) {
      sum.termination = Termination::kConverged;
      break;
    }
    for (std::uint32_t i = 0; i < p.num_poses; ++i) {
      cand_poses_[i] = block_[i] < 0 ? p.poses[i] : SE3::Exp(dp_[i]) * p.poses[i];
    }
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) cand_landmarks_[j] = p.landmarks[j] + dl_[j];
    double new_cost = kInf;
    const bool valid = CostOf(p, cand_poses_, cand_landmarks_, obs_used_, &new_cost);
    const double predicted = ModelDecrease(p, mu);
    const double actual = cost - new_cost;
    const double rho = predicted > 0.0 ? actual / predicted : -1.0;
    if (valid && std::isfinite(new_cost) && rho > o.min_relative_decrease) {
      for (std::uint32_t i = 0; i < p.num_poses; ++i) p.poses[i] = cand_poses_[i];
      for (std::uint32_t j = 0; j < p.num_landmarks; ++j) p.landmarks[j] = cand_landmarks_[j];
      ++sum.accepted;
      const double t = 2.0 * rho - 1.0;
      radius = std::fmin(o.max_radius, radius / std::fmax(1.0 / 3.0, 1.0 - t * t * t));
      nu = 2.0;
      const double old_cost = cost;
      sum.final_cost = cost = new_cost;
      if (std::fabs(actual) <= o.cost_tolerance * old_cost) {
        sum.termination = Termination::kConverged;
        break;
      }
      if (DeadlinePassed(o)) {
        sum.termination = Termination::kDeadline;
        break;
      }
      double relinearized = 0.0;
      if (!Linearize(p, &relinearized)) {
        sum.termination = Termination::kNumericalFailure;
        break;
      }
      cost = relinearized;
    } else {
      radius /= nu;
      nu *= 2.0;
      if (radius < o.min_radius) {
        sum.termination = Termination::kNoProgress;
        break;
      }
    }
  }
  sum.final_cost = cost;
  return sum;
}

}  // namespace swba
