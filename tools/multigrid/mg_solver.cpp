#include "mg_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace swba::mg {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

}  // namespace

double MgStats::MeanFactor() const { return factor_steps > 0 ? std::exp(log_factor_sum / factor_steps) : 0.0; }

MgSolver::MgSolver(const BaProblem& p, const std::vector<double>& times, const MgOptions& o) : opt_(o) {
  node_.assign(p.num_poses, -1);
  std::vector<double> node_times;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    if (p.pose_fixed != nullptr && p.pose_fixed[i] != 0) continue;
    node_[i] = static_cast<std::int32_t>(node_times.size());
    node_times.push_back(times[i]);
  }
  // Fine pattern: every pair of free poses that see a common landmark.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> pairs;
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      for (std::uint32_t b = p.landmark_begin[j]; b < p.landmark_begin[j + 1]; ++b) {
        const std::int32_t na = node_[p.observations[a].pose], nb = node_[p.observations[b].pose];
        if (na >= 0 && nb >= 0) pairs.emplace_back(na, nb);
      }
    }
  }
  BlockCsr fine;
  fine.BuildPattern(static_cast<std::uint32_t>(node_times.size()), &pairs);
  pair_off_.assign(p.num_landmarks + 1, 0);
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    const std::uint32_t t = p.landmark_begin[j + 1] - p.landmark_begin[j];
    pair_off_[j + 1] = pair_off_[j] + t * t;
  }
  pair_slot_.assign(pair_off_[p.num_landmarks], kNone);
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    const std::uint32_t b0 = p.landmark_begin[j], t = p.landmark_begin[j + 1] - b0;
    for (std::uint32_t a = 0; a < t; ++a) {
      for (std::uint32_t b = 0; b < t; ++b) {
        const std::int32_t na = node_[p.observations[b0 + a].pose], nb = node_[p.observations[b0 + b].pose];
        if (na >= 0 && nb >= 0) {
          pair_slot_[pair_off_[j] + a * t + b] =
              fine.Find(static_cast<std::uint32_t>(na), static_cast<std::uint32_t>(nb));
        }
      }
    }
  }
  h_.Setup(fine, node_times, o.hierarchy);
  r_.assign(p.num_observations, Vec3::Zero());
  Jp_.assign(p.num_observations, Mat36::Zero());
  Jl_.assign(p.num_observations, Mat3::Zero());
  used_.assign(p.num_observations, 1);
  U_.assign(p.num_poses, Mat6::Zero());
  gp_.assign(p.num_poses, Vec6::Zero());
  V_.assign(p.num_landmarks, Mat3::Zero());
  Vinv_.assign(p.num_landmarks, Mat3::Zero());
  gl_.assign(p.num_landmarks, Vec3::Zero());
  dl_.assign(p.num_landmarks, Vec3::Zero());
  cand_poses_.resize(p.num_poses);
  cand_landmarks_.resize(p.num_landmarks);
}

bool MgSolver::Cost(const BaProblem& p, const SE3* poses, const Vec3* landmarks, double* cost) const {
  double c = 0.0;
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    if (used_[a] == 0) continue;
    const BaObservation& o = p.observations[a];
    Vec3 uvu;
    if (!p.camera.ProjectWorld(poses[o.pose], landmarks[o.landmark], &uvu).ok()) return false;
    c += 0.5 * ((uvu - o.z) / p.sigma_px).squaredNorm();
  }
  *cost = c;
  return std::isfinite(c);
}

bool MgSolver::Linearize(const BaProblem& p, double* cost) {
  std::fill(U_.begin(), U_.end(), Mat6::Zero());
  std::fill(gp_.begin(), gp_.end(), Vec6::Zero());
  std::fill(V_.begin(), V_.end(), Mat3::Zero());
  std::fill(gl_.begin(), gl_.end(), Vec3::Zero());
  double c = 0.0;
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const BaObservation& o = p.observations[a];
    Vec3 uvu;
    Mat36 Jp;
    Mat3 Jl;
    used_[a] = o.active && p.camera.ProjectWorld(p.poses[o.pose], p.landmarks[o.landmark], &uvu, &Jp, &Jl).ok();
    if (used_[a] == 0) continue;
    const double w = 1.0 / p.sigma_px;
    r_[a] = (uvu - o.z) * w;
    Jp_[a] = Jp * w;
    Jl_[a] = Jl * w;
    c += 0.5 * r_[a].squaredNorm();
    U_[o.pose].noalias() += Jp_[a].transpose() * Jp_[a];
    gp_[o.pose].noalias() += Jp_[a].transpose() * r_[a];
    V_[o.landmark].noalias() += Jl_[a].transpose() * Jl_[a];
    gl_[o.landmark].noalias() += Jl_[a].transpose() * r_[a];
  }
  *cost = c;
  return std::isfinite(c);
}

// S = U + mu D - sum_j W_j (V_j + mu D_j)^-1 W_j^T over the free poses; rhs = -(g_p - W V^-1 g_l).
bool MgSolver::BuildSystem(const BaProblem& p, double mu) {
  BlockCsr& S = h_.fine();
  S.SetZero();
  rhs_.assign(6 * static_cast<std::size_t>(S.n), 0.0);
  auto damp = [&](double d) { return mu * std::min(std::max(d, opt_.min_diagonal), opt_.max_diagonal); };
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    if (node_[i] < 0) continue;
    const std::uint32_t n = static_cast<std::uint32_t>(node_[i]);
    Mat6& d = S.val[S.diag[n]];
    d += U_[i];
    for (int k = 0; k < 6; ++k) d(k, k) += damp(U_[i](k, k));
    Eigen::Map<Vec6>(rhs_.data() + 6 * n) = -gp_[i];
  }
  Eigen::Matrix<double, 6, 3> Y[64], W[64];
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    Mat3 Vd = V_[j];
    for (int k = 0; k < 3; ++k) Vd(k, k) += damp(V_[j](k, k));
    const Eigen::LLT<Mat3> llt(Vd);
    if (llt.info() != Eigen::Success) return false;
    Vinv_[j] = llt.solve(Mat3::Identity());
    const std::uint32_t b0 = p.landmark_begin[j], t = p.landmark_begin[j + 1] - b0;
    for (std::uint32_t a0 = 0; a0 < t; a0 += 64) {
      // Tracks longer than 64 are handled in chunks of 64 x 64 pairs.
      for (std::uint32_t b1 = 0; b1 < t; b1 += 64) {
        const std::uint32_t ea = std::min(t, a0 + 64), eb = std::min(t, b1 + 64);
        for (std::uint32_t a = a0; a < ea; ++a) {
          W[a - a0] = Jp_[b0 + a].transpose() * Jl_[b0 + a];
          Y[a - a0] = W[a - a0] * Vinv_[j];
        }
        for (std::uint32_t b = b1; b < eb; ++b) {
          if (used_[b0 + b] == 0) continue;
          const Eigen::Matrix<double, 6, 3> Wb = Jp_[b0 + b].transpose() * Jl_[b0 + b];
          for (std::uint32_t a = a0; a < ea; ++a) {
            const std::uint32_t slot = pair_slot_[pair_off_[j] + a * t + b];
            if (slot == kNone || used_[b0 + a] == 0) continue;
            S.val[slot].noalias() -= Y[a - a0] * Wb.transpose();
          }
        }
        if (b1 == 0) {
          for (std::uint32_t a = a0; a < ea; ++a) {
            const std::int32_t n = node_[p.observations[b0 + a].pose];
            if (n >= 0 && used_[b0 + a] != 0) Eigen::Map<Vec6>(rhs_.data() + 6 * n) += Y[a - a0] * gl_[j];
          }
        }
      }
    }
  }
  return true;
}

// dl_j = -(V_j + mu D_j)^-1 (g_j + W_j^T dp), with the damped inverse of BuildSystem.
void MgSolver::BackSubstitute(const BaProblem& p) {
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    Vec3 acc = gl_[j];
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      const std::int32_t n = node_[p.observations[a].pose];
      if (n < 0 || used_[a] == 0) continue;
      acc.noalias() += Jl_[a].transpose() * (Jp_[a] * Eigen::Map<const Vec6>(dx_.data() + 6 * n));
    }
    dl_[j] = -Vinv_[j] * acc;
  }
}

// L(0) - L(h) of the undamped Gauss-Newton model.
double MgSolver::ModelDecrease(const BaProblem& p) const {
  double d = 0.0;
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    if (used_[a] == 0) continue;
    const BaObservation& o = p.observations[a];
    Vec3 lin = r_[a] + Jl_[a] * dl_[o.landmark];
    if (node_[o.pose] >= 0) lin.noalias() += Jp_[a] * Eigen::Map<const Vec6>(dx_.data() + 6 * node_[o.pose]);
    d += 0.5 * (r_[a].squaredNorm() - lin.squaredNorm());
  }
  return d;
}

MgStats MgSolver::Solve(BaProblem* problem) {
  BaProblem& p = *problem;
  MgStats st;
  const auto t0 = Clock::now();
  auto tp = Clock::now();
  double cost = 0.0;
  if (!Linearize(p, &cost)) return st;
  st.t_linearize += Since(tp);
  st.initial_cost = st.final_cost = cost;
  st.trace.push_back({Since(t0), cost, 0, 0});
  double radius = opt_.initial_radius, nu = 2.0;
  const bool mg = opt_.inner == InnerSolver::kMultigridPcg || opt_.inner == InnerSolver::kVCycle;
  while (st.iterations < opt_.max_iterations) {
    if (opt_.target_cost > 0.0 && cost <= opt_.target_cost) break;
    const double mu = 1.0 / radius;
    tp = Clock::now();
    bool ok = BuildSystem(p, mu);
    st.t_schur += Since(tp);
    tp = Clock::now();
    ok = ok && h_.Build(mg);
    st.t_summary += Since(tp);
    InnerResult in;
    if (ok) {
      tp = Clock::now();
      in = h_.Solve(opt_.inner, rhs_, opt_.forcing, opt_.max_inner, &dx_);
      st.t_inner += Since(tp);
      ok = in.ok;
    }
    ++st.iterations;
    st.inner += in.iterations;
    if (ok && in.iterations > 0 && in.residual_ratio > 0.0 && opt_.inner != InnerSolver::kSparseCholesky) {
      st.log_factor_sum += std::log(in.residual_ratio) / in.iterations;
      ++st.factor_steps;
    }
    bool accepted = false;
    if (ok) {
      tp = Clock::now();
      BackSubstitute(p);
      for (std::uint32_t i = 0; i < p.num_poses; ++i) {
        cand_poses_[i] = node_[i] < 0 ? p.poses[i] : SE3::Exp(Eigen::Map<const Vec6>(dx_.data() + 6 * node_[i])) * p.poses[i];
      }
      for (std::uint32_t j = 0; j < p.num_landmarks; ++j) cand_landmarks_[j] = p.landmarks[j] + dl_[j];
      double new_cost = 0.0;
      const bool valid = Cost(p, cand_poses_.data(), cand_landmarks_.data(), &new_cost);
      const double predicted = ModelDecrease(p);
      const double actual = cost - new_cost;
      const double rho = predicted > 0.0 ? actual / predicted : -1.0;
      st.t_candidate += Since(tp);
      if (valid && rho > opt_.min_relative_decrease) {
        accepted = true;
        std::copy(cand_poses_.begin(), cand_poses_.end(), p.poses);
        std::copy(cand_landmarks_.begin(), cand_landmarks_.end(), p.landmarks);
        ++st.accepted;
        const double t = 2.0 * rho - 1.0;
        radius = std::fmin(1e16, radius / std::fmax(1.0 / 3.0, 1.0 - t * t * t));
        nu = 2.0;
        const double old_cost = cost;
        st.final_cost = cost = new_cost;
        st.trace.push_back({Since(t0), cost, st.iterations, st.inner});
        if (std::fabs(actual) <= opt_.cost_tolerance * old_cost) break;
        tp = Clock::now();
        if (!Linearize(p, &cost)) break;
        st.t_linearize += Since(tp);
      }
    }
    if (!accepted) {
      radius /= nu;
      nu *= 2.0;
      if (radius < 1e-32) break;
    }
  }
  st.final_cost = cost;
  return st;
}

}  // namespace swba::mg
