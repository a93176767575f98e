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
// For landmark j seen by poses a < b < ..., the only blocks it touches are S_ab. With
// Y_a = -W_aj (V_j + mu D_j)^-1 (6x3, once per landmark and pose) the lower triangle gets
//
//          a          b
//   a [ Y_a W_a^T      .     ]       lower triangle only; the Cholesky reads only it.
//   b [ Y_b W_a^T  Y_b W_b^T ]
//
// Stacking the Y_b of consecutive poses b = a, a+1, ... makes block column a one contiguous
// run of rows, as in S's column-major storage, so the update of a block column is a rank-3
// update of a tall column segment: AddRank3 below, 12 rows (two blocks) at a time.
// Measurements and the alternatives tried: docs/solver_performance.md.
#include "estimator/ba/solver.hpp"

#include "estimator/ba/dense_cholesky.hpp"

#include <cmath>
#include <cstring>
#include <limits>

namespace swba {

namespace {
// Eigen::Index is 32-bit on armhf: block offsets from uint32 counters go through this.
inline Eigen::Index Off6(std::uint32_t k) { return 6 * static_cast<Eigen::Index>(k); }
using Mat63 = Eigen::Matrix<double, 6, 3>;

constexpr double kInf = std::numeric_limits<double>::infinity();

inline double Clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
// The prior's tangent-space offset of its k-th pose: dx_k = Log(T_k T0_k^-1).
inline Vec6 PriorDelta(const PosePriorView& pr, const SE3* poses, std::uint32_t k) {
  return (poses[pr.pose_index[k]] * pr.linearization_point[k].Inverse()).Log();
}


// Reprojection residual of one observation, kRows = 3 (stereo) or 2 (mono) (Cost only;
// the solver's own loops use the lane versions below).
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


// A column segment of kRows doubles as SIMD registers: kFull packets, kHalves half packets
// and kRows - kTail scalars (the kernels below are written for any SIMD width).
template <int kRows>
struct RowPackets {
  using Packet = Eigen::internal::packet_traits<double>::type;
  using Half = Eigen::internal::packet_traits<double>::half;
  static constexpr int kP = static_cast<int>(sizeof(Packet) / sizeof(double));
  static constexpr int kH = static_cast<int>(sizeof(Half) / sizeof(double));
  static constexpr int kFull = kRows / kP;
  static constexpr int kHalves = kH < kP ? (kRows - kFull * kP) / kH : 0;
  static constexpr int kTail = kFull * kP + kHalves * kH;
};

// S(0:kRows, 0:6) += Y(0:kRows, 0:3) W(0:6, 0:3)^T for column-major S (leading dimension
// lds), Y (ldy) and W (ldw): the rank-3 update of the Schur complement (Y = -W V^-1). Written with Eigen's
// packet primitives so that every multiply-add is one FMA into S (an Eigen lazy product
// would form the product and then add it: one more operation per packet), with Y held in
// registers across the six columns. Packet, half packet and scalar tails make it portable
// to any SIMD width (scalar on targets without double SIMD).
template <int kRows>
inline void AddRank3(double* s, Eigen::Index lds, const double* y, Eigen::Index ldy,
                     const double* w, Eigen::Index ldw) {
  namespace ei = Eigen::internal;
  using Packet = typename RowPackets<kRows>::Packet;
  using Half = typename RowPackets<kRows>::Half;
  constexpr int kP = RowPackets<kRows>::kP, kH = RowPackets<kRows>::kH;
  constexpr int kFull = RowPackets<kRows>::kFull, kHalves = RowPackets<kRows>::kHalves;
  constexpr int kTail = RowPackets<kRows>::kTail;
  Packet yf[3][kFull > 0 ? static_cast<std::size_t>(kFull) : 1u];
  Half yh[3][kHalves > 0 ? static_cast<std::size_t>(kHalves) : 1u];
  for (int k = 0; k < 3; ++k) {
    for (int f = 0; f < kFull; ++f) yf[k][f] = ei::ploadu<Packet>(y + k * ldy + f * kP);
    for (int h = 0; h < kHalves; ++h) yh[k][h] = ei::ploadu<Half>(y + k * ldy + kFull * kP + h * kH);
  }
  for (int col = 0; col < 6; ++col) {
    const double w0 = w[col], w1 = w[ldw + col], w2 = w[2 * ldw + col];
    double* sc = s + col * lds;
    if (kFull > 0) {
      const Packet p0 = ei::pset1<Packet>(w0), p1 = ei::pset1<Packet>(w1), p2 = ei::pset1<Packet>(w2);
      for (int f = 0; f < kFull; ++f) {
        Packet acc = ei::ploadu<Packet>(sc + f * kP);
        acc = ei::pmadd(yf[0][f], p0, acc);
        acc = ei::pmadd(yf[1][f], p1, acc);
        acc = ei::pmadd(yf[2][f], p2, acc);
        ei::pstoreu(sc + f * kP, acc);
      }
    }
    if (kHalves > 0) {
      const Half h0 = ei::pset1<Half>(w0), h1 = ei::pset1<Half>(w1), h2 = ei::pset1<Half>(w2);
      for (int h = 0; h < kHalves; ++h) {
        double* sh = sc + kFull * kP + h * kH;
        Half acc = ei::ploadu<Half>(sh);
        acc = ei::pmadd(yh[0][h], h0, acc);
        acc = ei::pmadd(yh[1][h], h1, acc);
        acc = ei::pmadd(yh[2][h], h2, acc);
        ei::pstoreu(sh, acc);
      }
    }
    for (int i = kTail; i < kRows; ++i) {
      sc[i] = ei::pmadd(y[i], w0, ei::pmadd(y[ldy + i], w1, ei::pmadd(y[2 * ldy + i], w2, sc[i])));
    }
  }
}

// S(0:kRows, 0:6) += sum_{l < g} Y_l(0:kRows, 0:3) W_l(0:6, 0:3)^T: the Schur update of a
// group of g landmarks seen by the same pose blocks (Y_l are the consecutive 3-column
// groups of y, ld ldy; w[l] is W_l of this block column, ld 6). S is loaded and stored
// once per group instead of once per landmark: a rank-3g update, with S's 12 x 3 (or
// 6 x 3) half of the block column held in registers across the g landmarks.
template <int kRows>
inline void AddRank3Group(double* s, Eigen::Index lds, const double* y, Eigen::Index ldy, int g,
                          const double* const* w) {
  namespace ei = Eigen::internal;
  using Packet = typename RowPackets<kRows>::Packet;
  using Half = typename RowPackets<kRows>::Half;
  constexpr int kP = RowPackets<kRows>::kP, kH = RowPackets<kRows>::kH;
  constexpr int kFull = RowPackets<kRows>::kFull, kHalves = RowPackets<kRows>::kHalves;
  constexpr int kTail = RowPackets<kRows>::kTail;
  static_assert(kTail == kRows, "the rows must be a whole number of (half) packets");
  for (int c0 = 0; c0 < 6; c0 += 3) {
    Packet af[3][kFull > 0 ? static_cast<std::size_t>(kFull) : 1u];
    Half ah[3][kHalves > 0 ? static_cast<std::size_t>(kHalves) : 1u];
    for (int c = 0; c < 3; ++c) {
      const double* sc = s + (c0 + c) * lds;
      for (int f = 0; f < kFull; ++f) af[c][f] = ei::ploadu<Packet>(sc + f * kP);
      for (int h = 0; h < kHalves; ++h) ah[c][h] = ei::ploadu<Half>(sc + kFull * kP + h * kH);
    }
    for (int l = 0; l < g; ++l) {
      const double* wl = w[l];
      for (int k = 0; k < 3; ++k) {
        const double* yk = y + (3 * l + k) * ldy;
        Packet yf[kFull > 0 ? static_cast<std::size_t>(kFull) : 1u];
        Half yh[kHalves > 0 ? static_cast<std::size_t>(kHalves) : 1u];
        for (int f = 0; f < kFull; ++f) yf[f] = ei::ploadu<Packet>(yk + f * kP);
        for (int h = 0; h < kHalves; ++h) yh[h] = ei::ploadu<Half>(yk + kFull * kP + h * kH);
        for (int c = 0; c < 3; ++c) {
          const double wv = wl[k * 6 + c0 + c];
          if (kFull > 0) {
            const Packet pw = ei::pset1<Packet>(wv);
            for (int f = 0; f < kFull; ++f) af[c][f] = ei::pmadd(yf[f], pw, af[c][f]);
          }
          if (kHalves > 0) {
            const Half hw = ei::pset1<Half>(wv);
            for (int h = 0; h < kHalves; ++h) ah[c][h] = ei::pmadd(yh[h], hw, ah[c][h]);
          }
        }
      }
    }
    for (int c = 0; c < 3; ++c) {
      double* sc = s + (c0 + c) * lds;
      for (int f = 0; f < kFull; ++f) ei::pstoreu(sc + f * kP, af[c][f]);
      for (int h = 0; h < kHalves; ++h) ei::pstoreu(sc + kFull * kP + h * kH, ah[c][h]);
    }
  }
}

// Four observations at a time, one per lane: a GCC/Clang vector of four doubles, which the
// compiler maps onto one AVX register, two SSE/NEON registers or four scalars. (Eigen's
// Array4d expressions in this loop were left as out-of-line assignment calls by the inliner.)
// Passed by reference only: by value its ABI depends on whether AVX is enabled (-Wpsabi).
typedef double Lanes __attribute__((vector_size(32)));
typedef long long LaneMask __attribute__((vector_size(32)));

inline void SqrtLanes(const Lanes& x, Lanes* out) {
#if defined(__AVX__)
  *out = __builtin_ia32_sqrtpd256(x);
#else
  for (int l = 0; l < 4; ++l) (*out)[l] = std::sqrt(x[l]);
#endif
}

// rho and rho' of RobustLoss::Evaluate on lanes (Huber and none in SIMD; Cauchy per lane).
inline void LossLanes(const RobustLoss& loss, const Lanes& s, Lanes* rho, Lanes* w) {
  switch (loss.type) {
    case LossType::kNone:
      *rho = s;
      *w = s * 0.0 + 1.0;
      return;
    case LossType::kHuber: {
      const double d = loss.scale, d2 = d * d;
      Lanes r;
      SqrtLanes(s, &r);
      const LaneMask inlier = s <= d2;
      *rho = inlier ? s : 2.0 * d * r - d2;
      *w = inlier ? s * 0.0 + 1.0 : d / r;
      return;
    }
    case LossType::kCauchy:
      break;
  }
  for (int l = 0; l < 4; ++l) {
    double wl = 1.0;
    (*rho)[l] = loss.Evaluate(s[l], &wl);
    (*w)[l] = wl;
  }
}

// One observation's inputs to a lane (all zero: padding or inactive).
struct LaneInput {
  double X0 = 0.0, X1 = 0.0, X2 = 0.0, z0 = 0.0, z1 = 0.0, z2 = 0.0, stereo = 0.0, valid = 0.0;
};

// Camera-frame point and whitened residual of kLanes observations of one pose.
struct LaneResidual {
  Lanes px, py, pz, iz, x, y, xr, r0, r1, r2, sq, stereo, active;
  LaneMask valid;  // active and in front of the camera (NaN depth: not valid)
};
inline void ResidualLanes(const Mat3& R, const Vec3& t, const LaneInput* in, double fx, double fy,
                          double cx, double cy, double baseline, double inv_sigma,
                          LaneResidual* o) {
  const Lanes X0 = {in[0].X0, in[1].X0, in[2].X0, in[3].X0};
  const Lanes X1 = {in[0].X1, in[1].X1, in[2].X1, in[3].X1};
  const Lanes X2 = {in[0].X2, in[1].X2, in[2].X2, in[3].X2};
  const Lanes z0 = {in[0].z0, in[1].z0, in[2].z0, in[3].z0};
  const Lanes z1 = {in[0].z1, in[1].z1, in[2].z1, in[3].z1};
  const Lanes z2 = {in[0].z2, in[1].z2, in[2].z2, in[3].z2};
  o->stereo = Lanes{in[0].stereo, in[1].stereo, in[2].stereo, in[3].stereo};
  o->active = Lanes{in[0].valid, in[1].valid, in[2].valid, in[3].valid};
  o->px = R(0, 0) * X0 + R(0, 1) * X1 + R(0, 2) * X2 + t(0);
  o->py = R(1, 0) * X0 + R(1, 1) * X1 + R(1, 2) * X2 + t(1);
  const Lanes pz_raw = R(2, 0) * X0 + R(2, 1) * X1 + R(2, 2) * X2 + t(2);
  // Behind the camera (or NaN): not valid, like an inactive observation.
  o->valid = (pz_raw > StereoPinhole::kMinDepth) & (o->active > 0.0);
  o->pz = o->valid ? pz_raw : 1.0;
  o->iz = 1.0 / o->pz;
  o->x = o->px * o->iz;
  o->y = o->py * o->iz;
  o->xr = (o->px - baseline) * o->iz;
  o->r0 = (fx * o->x + cx - z0) * inv_sigma;
  o->r1 = (fy * o->y + cy - z1) * inv_sigma;
  o->r2 = o->stereo * ((fx * o->xr + cx - z2) * inv_sigma);
  o->sq = o->r0 * o->r0 + o->r1 * o->r1 + o->r2 * o->r2;
}

// W of kLanes observations, entry-major (Wl[e][lane]), stored per observation: 4x4
// transposes for entries 0-15 (one 4-double store per observation and 4 entries), scalar
// stores for 16 and 17. Padding slots (kNoObservation) are not stored.
inline void StoreTransposed(const Lanes* Wl, const std::uint32_t* obs, Eigen::Matrix<double, 6, 3>* W) {
  // __builtin_shufflevector: GCC >= 12 and Clang.
  for (int e = 0; e < 16; e += 4) {
    const Lanes t0 = __builtin_shufflevector(Wl[e], Wl[e + 1], 0, 4, 2, 6);
    const Lanes t1 = __builtin_shufflevector(Wl[e], Wl[e + 1], 1, 5, 3, 7);
    const Lanes t2 = __builtin_shufflevector(Wl[e + 2], Wl[e + 3], 0, 4, 2, 6);
    const Lanes t3 = __builtin_shufflevector(Wl[e + 2], Wl[e + 3], 1, 5, 3, 7);
    const Lanes per_obs[4] = {__builtin_shufflevector(t0, t2, 0, 1, 4, 5),
                              __builtin_shufflevector(t1, t3, 0, 1, 4, 5),
                              __builtin_shufflevector(t0, t2, 2, 3, 6, 7),
                              __builtin_shufflevector(t1, t3, 2, 3, 6, 7)};
    for (int l = 0; l < 4; ++l) {
      if (obs[l] != 0xFFFFFFFFu) std::memcpy(W[obs[l]].data() + e, &per_obs[l], sizeof(Lanes));
    }
  }
  for (int l = 0; l < 4; ++l) {
    if (obs[l] == 0xFFFFFFFFu) continue;
    W[obs[l]](4, 2) = Wl[16][l];
    W[obs[l]](5, 2) = Wl[17][l];
  }
}

// Per-lane sums of one pose's U (upper triangle without U01 = 0: 5 of the top-left block,
// 9 of the top-right, 6 of the bottom-right) and g_p (6) while its observations are
// linearized.
struct PoseLanes {
  static constexpr int kSums = 26;
  Lanes u[kSums] = {};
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
    case Termination::kRefused: return "refused";
  }
  return "unknown";
}

Status BaSolver::Init(const SolverCapacity& cap, Arena* arena) noexcept {
  cap_ = cap;
  const std::size_t np = cap.max_poses, nl = cap.max_landmarks, no = cap.max_observations;
  const std::size_t slots = no + (kLanes - 1) * np;
  slot_begin_ = arena->Allocate<std::uint32_t>(np + 1);
  slot_obs_ = arena->Allocate<std::uint32_t>(slots);
  slot_landmark_ = arena->Allocate<std::uint32_t>(slots);
  slot_fill_ = arena->Allocate<std::uint32_t>(np);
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
  dp3_ = arena->Allocate<Eigen::Array<double, 18, 1>>(np);
  cand_poses_ = arena->Allocate<SE3>(np);
  R_ = arena->Allocate<Mat3>(np);
  rel_cross_ = arena->Allocate<Mat6>(cap.max_relative);
  S_ = arena->Allocate<double>(36 * np * np);
  rhs_ = arena->Allocate<double>(6 * np);
  ys_ = arena->Allocate<double>(18 * np);
  wblock_ = arena->Allocate<const double*>(np);
  wsum_ = arena->Allocate<Mat63>(np);
  present_ = arena->Allocate<std::uint8_t>(np);
  run_begin_ = arena->Allocate<std::int32_t>(np);
  run_end_ = arena->Allocate<std::int32_t>(np);
  lm_order_ = arena->Allocate<std::uint32_t>(nl);
  lm_tmp_ = arena->Allocate<std::uint32_t>(nl);
  lm_count_ = arena->Allocate<std::uint32_t>(np + 3);
  group_y_ = arena->Allocate<double>(18 * np * kGroup);
  group_w_ = arena->Allocate<const double*>(np * kGroup);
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
  cost += PoseFactorCost(p, poses) + LandmarkPriorCost(p, poses, landmarks);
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
  cost += PoseFactorCost(p, poses) + LandmarkPriorCost(p, poses, landmarks);
  *cost_out = cost;
  return std::isfinite(cost);
}

double BaSolver::LandmarkPriorCost(const BaProblem& p, const SE3* poses, const Vec3* landmarks) const noexcept {
  double cost = 0.0;
  if (p.landmark_prior != nullptr) {
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
      const LandmarkPrior& lp = p.landmark_prior[j];
      if (lp.active) cost += lp.Cost(landmarks[j]);
    }
  }
  if (p.point_prior != nullptr) {
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
      const CameraPointPrior& cp = p.point_prior[j];
      if (cp.active) cost += cp.Cost(poses[cp.pose] * landmarks[j]);
    }
  }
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
    const Vec3 p_cur = p.poses[i] * p.landmarks[j];
    cost += cp.Cost(p_cur);  // always, as LandmarkPriorCost counts it
    // Its blocks live in the observation's W: skipped with it (behind the camera) this step.
    if (a == kNoObservation || obs_used_[a] == 0) continue;
    const SE3* fej = FejPose(p, i);  // strict FEJ: Jacobians at the prior's T0
    const SE3& T_lin = fej != nullptr ? *fej : p.poses[i];
    const Vec3 p_c = fej != nullptr ? Vec3(T_lin * p.landmarks[j]) : p_cur;
    const Mat3 R = T_lin.rotation().Matrix();
    const Vec3 jv = cp.Gradient(p_cur);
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

const SE3* BaSolver::FejPose(const BaProblem& p, std::uint32_t pose) noexcept {
  if (!p.fej_all_factors) return nullptr;
  for (std::uint32_t k = 0; k < p.prior.num_poses; ++k) {
    if (p.prior.pose_index[k] == pose) return &p.prior.linearization_point[k];
  }
  return nullptr;
}

bool BaSolver::Linearize(const BaProblem& p, double* cost_out) noexcept {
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
  const double inv_sigma = 1.0 / p.sigma_px;
  double cost = 0.0;
  // Per observation the Jacobians factor through the camera-frame point p_c:
  //   r = pi(p_c) - z,  J_pc = d r / d p_c (sparse: rows [a 0 b0; 0 c b1; a 0 b2]),
  //   E = J_pc R (landmark),  F = J_pc G with G = [I, -hat(p_c)] (pose, left perturbation).
  // With M = J_pc^T J_pc (3x3) and j = J_pc^T r every block is a small product:
  //   V += R^T M R,  g_l += R^T j,  W = F^T E = [M R; hat(p_c) M R],
  //   U += [M, -M hat(p_c); hat(p_c) M, -hat(p_c) M hat(p_c)],  g_p += [j; p_c x j].
  // The observations are taken pose by pose, kLanes at a time, one per SIMD lane: R and t
  // are shared by the lanes, U and g_p are summed per lane and reduced once per pose, only
  // the landmark terms V, g_l are scattered. Padding and skipped observations have weight 0.
  const double fx = p.camera.fx, fy = p.camera.fy, cx = p.camera.cx, cy = p.camera.cy;
  const double baseline = p.camera.baseline;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    // Strict FEJ (BaProblem::fej_all_factors): on a prior pose the Jacobians are taken at
    // its linearization point T0 (R, t below), the residual at the current pose.
    const SE3* fej = FejPose(p, i);
    Mat3 R_fej;
    if (fej != nullptr) R_fej = fej->rotation().Matrix();
    const Mat3& R = fej != nullptr ? R_fej : R_[i];
    const Vec3& t = fej != nullptr ? fej->translation() : p.poses[i].translation();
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
      if (fej != nullptr) {
        LaneResidual cur;
        ResidualLanes(R_[i], p.poses[i].translation(), in, fx, fy, cx, cy, baseline, inv_sigma, &cur);
        res.valid = res.valid & cur.valid;
        res.r0 = cur.r0;
        res.r1 = cur.r1;
        res.r2 = cur.r2;
        res.sq = cur.sq;
      }
      const LaneMask valid = res.valid;
      const Lanes &px = res.px, &py = res.py, &pz = res.pz, &iz = res.iz;
      const Lanes &x = res.x, &y = res.y, &xr = res.xr, &stereo = res.stereo;
      const Lanes &r0 = res.r0, &r1 = res.r1, &r2 = res.r2;
      Lanes rho, w;
      LossLanes(p.loss, res.sq, &rho, &w);
      rho = valid ? rho : 0.0;
      w = valid ? w : 0.0;
      cost += 0.5 * rho[0];
      cost += 0.5 * rho[1];
      cost += 0.5 * rho[2];
      cost += 0.5 * rho[3];
      Lanes sw;
      SqrtLanes(w, &sw);
      const Lanes rw0 = sw * r0, rw1 = sw * r1, rw2 = sw * r2;
      const Lanes scale = sw * inv_sigma;
      const Lanes ja = (scale * fx) * iz, jc = (scale * fy) * iz;
      const Lanes ja2 = stereo * ja;  // J(2,0); zero for mono
      const Lanes b0 = -ja * x, b1 = -jc * y, b2 = -ja2 * xr;
      // M = J^T J (M01 = 0) and j = J^T r_w.
      const Lanes m00 = ja * ja + ja2 * ja2, m02 = ja * b0 + ja2 * b2, m11 = jc * jc;
      const Lanes m12 = jc * b1, m22 = b0 * b0 + b1 * b1 + b2 * b2;
      const Lanes j0 = ja * rw0 + ja2 * rw2, j1 = jc * rw1, j2 = b0 * rw0 + b1 * rw1 + b2 * rw2;
      // B = M R, column c in B[c][0..2].
      Lanes B[3][3];
      for (int c = 0; c < 3; ++c) {
        B[c][0] = m00 * R(0, c) + m02 * R(2, c);
        B[c][1] = m11 * R(1, c) + m12 * R(2, c);
        B[c][2] = m02 * R(0, c) + m12 * R(1, c) + m22 * R(2, c);
      }
      // Landmark terms V += R^T B (symmetric), g_l += R^T j, scattered per lane.
      Lanes h[9];
      h[0] = R(0, 0) * B[0][0] + R(1, 0) * B[0][1] + R(2, 0) * B[0][2];
      h[1] = R(0, 0) * B[1][0] + R(1, 0) * B[1][1] + R(2, 0) * B[1][2];
      h[2] = R(0, 0) * B[2][0] + R(1, 0) * B[2][1] + R(2, 0) * B[2][2];
      h[3] = R(0, 1) * B[1][0] + R(1, 1) * B[1][1] + R(2, 1) * B[1][2];
      h[4] = R(0, 1) * B[2][0] + R(1, 1) * B[2][1] + R(2, 1) * B[2][2];
      h[5] = R(0, 2) * B[2][0] + R(1, 2) * B[2][1] + R(2, 2) * B[2][2];
      h[6] = R(0, 0) * j0 + R(1, 0) * j1 + R(2, 0) * j2;
      h[7] = R(0, 1) * j0 + R(1, 1) * j1 + R(2, 1) * j2;
      h[8] = R(0, 2) * j0 + R(1, 2) * j1 + R(2, 2) * j2;
      for (std::uint32_t l = 0; l < kLanes; ++l) {
        const std::uint32_t a = slot_obs_[s0 + l];
        if (a == kNoObservation) continue;
        obs_used_[a] = valid[l] != 0 ? 1 : 0;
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
      // W = [B; p_c x B] column by column, stored per observation (column-major 6x3).
      Lanes Wl[18];
      for (int c = 0; c < 3; ++c) {
        Wl[6 * c + 0] = B[c][0];
        Wl[6 * c + 1] = B[c][1];
        Wl[6 * c + 2] = B[c][2];
        Wl[6 * c + 3] = py * B[c][2] - pz * B[c][1];
        Wl[6 * c + 4] = pz * B[c][0] - px * B[c][2];
        Wl[6 * c + 5] = px * B[c][1] - py * B[c][0];
      }
      StoreTransposed(Wl, slot_obs_ + s0, W_);
      // K = M hat(p_c)^T: column c is M (e_c x p_c), with
      //   e_0 x p = (0, -pz, py), e_1 x p = (pz, 0, -px), e_2 x p = (-py, px, 0).
      const Lanes k00 = m02 * py, k10 = m12 * py - m11 * pz, k20 = m22 * py - m12 * pz;
      const Lanes k01 = m00 * pz - m02 * px, k11 = -m12 * px, k21 = m02 * pz - m22 * px;
      const Lanes k02 = -m00 * py, k12 = m11 * px, k22 = m12 * px - m02 * py;
      acc.u[0] += m00;
      acc.u[1] += m02;
      acc.u[2] += m11;
      acc.u[3] += m12;
      acc.u[4] += m22;
      acc.u[5] += k00;
      acc.u[6] += k10;
      acc.u[7] += k20;
      acc.u[8] += k01;
      acc.u[9] += k11;
      acc.u[10] += k21;
      acc.u[11] += k02;
      acc.u[12] += k12;
      acc.u[13] += k22;
      // hat(p_c) K, upper triangle: (p x K(:, c))_r.
      acc.u[14] += py * k20 - pz * k10;
      acc.u[15] += py * k21 - pz * k11;
      acc.u[16] += pz * k01 - px * k21;
      acc.u[17] += py * k22 - pz * k12;
      acc.u[18] += pz * k02 - px * k22;
      acc.u[19] += px * k12 - py * k02;
      acc.u[20] += j0;
      acc.u[21] += j1;
      acc.u[22] += j2;
      acc.u[23] += py * j2 - pz * j1;
      acc.u[24] += pz * j0 - px * j2;
      acc.u[25] += px * j1 - py * j0;
    }
    if (!free_pose) continue;
    double u[PoseLanes::kSums];
    for (int k = 0; k < PoseLanes::kSums; ++k) u[k] = (acc.u[k][0] + acc.u[k][1]) + (acc.u[k][2] + acc.u[k][3]);
    Mat6& U = U_[i];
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
    for (int r = 0; r < 6; ++r) g_p_[i](r) = u[20 + r];
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    Mat3& V = V_[j];
    V(1, 0) = V(0, 1);
    V(2, 0) = V(0, 2);
    V(2, 1) = V(1, 2);
  }
  if (p.point_prior != nullptr) cost += LinearizePointPriors(p);
  if (p.landmark_prior != nullptr) {
    // Landmark priors (anchors) add to the landmark's own 3x3 block only: V += H, g += H dX + b.
    for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
      const LandmarkPrior& lp = p.landmark_prior[j];
      if (!lp.active) continue;
      V_[j] += lp.H;
      g_l_[j] += lp.Gradient(p.landmarks[j]);
      cost += lp.Cost(p.landmarks[j]);
    }
  }
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    Mat6 Ja, Jb;
    const Vec6 r = f.Evaluate(p.poses[f.a], p.poses[f.b], &Ja, &Jb);
    const SE3* fa = FejPose(p, f.a);
    const SE3* fb = FejPose(p, f.b);
    if (fa != nullptr || fb != nullptr) {  // strict FEJ: Jacobians at the prior's T0
      (void)f.Evaluate(fa != nullptr ? *fa : p.poses[f.a], fb != nullptr ? *fb : p.poses[f.b], &Ja, &Jb);
    }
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
  }
  *cost_out = cost;
  return std::isfinite(cost);
}

void BaSolver::BuildReducedSystem(const BaProblem& p, double mu) noexcept {
  const int n = 6 * n_blocks_;
  Eigen::Map<Eigen::MatrixXd> S(S_, n, n);
  Eigen::Map<Eigen::VectorXd> rhs(rhs_, n);
  S.setZero();
  for (std::int32_t b = 0; b < n_blocks_; ++b) present_[b] = 0;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    if (b < 0) continue;
    Mat6 Ud = U_[i];
    for (int d = 0; d < 6; ++d) {
      Ud(d, d) += mu * Clamp(U_[i](d, d), min_diagonal_, max_diagonal_);
    }
    S.block<6, 6>(6 * b, 6 * b) = Ud;
    rhs.segment<6>(6 * b) = -g_p_[i];
  }
  // Landmarks in the order of OrderLandmarks (by span): consecutive landmarks seen once by
  // every block of the same span [lo, hi] form a group of up to kGroup, whose Schur terms
  // go into S by one rank-3g update per block column (AddRank3Group). Others go alone.
  int group = 0, group_lo = -1, group_hi = -1;
  // Locals: the stores into present_ and wblock_ below could alias p's arrays, which
  // would make the compiler reload them for every observation.
  const BaObservation* const observations = p.observations;
  const std::uint32_t* const landmark_begin = p.landmark_begin;
  const std::uint8_t* const used = obs_used_;
  const std::int32_t* const block_of = block_;
  std::uint8_t* const present_abs = present_;
  const double** const wblock_abs = wblock_;
  for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
    const std::uint32_t j = lm_order_[q];
    const std::uint32_t begin = landmark_begin[j], end = landmark_begin[j + 1];
    lm_ok_[j] = 0;
    dl_[j].setZero();
    // One pass over the landmark's observations: its span [lo, hi] of pose blocks, and per
    // block of the span its W (a pose seeing the point twice sums its W, since sum_ab W_a
    // V^-1 W_b^T over observation pairs equals the same sum over blocks of the per-block
    // sums). present_ and wblock_ are indexed by block and cleared again below.
    bool any = false, twice = false;
    int lo = n_blocks_, hi = -1, blocks = 0;
    for (std::uint32_t a = begin; a < end; ++a) {
      if (used[a] == 0) continue;
      any = true;
      const int b = block_of[observations[a].pose];
      if (b < 0) continue;
      lo = b < lo ? b : lo;
      hi = b > hi ? b : hi;
      if (present_abs[b] == 0) {
        present_abs[b] = 1;
        wblock_abs[b] = W_[a].data();
        ++blocks;
      } else {  // a second observation from this pose
        twice = true;
        Mat63& sum = wsum_[b];
        if (wblock_abs[b] != sum.data()) sum = Eigen::Map<const Mat63>(wblock_abs[b]);
        sum += W_[a];
        wblock_abs[b] = sum.data();
      }
    }
    if (!any) continue;
    Mat3 Vd = V_[j];
    for (int d = 0; d < 3; ++d) Vd(d, d) += mu * Clamp(V_[j](d, d), min_diagonal_, max_diagonal_);
    const double det = Vd.determinant();
    if (!(det > 0.0) || !std::isfinite(det)) {  // left out of this step
      for (int b = lo; b <= hi; ++b) present_[b] = 0;
      continue;
    }
    const Mat3 Vinv = Vd.inverse();
    V_inv_[j] = Vinv;
    lm_ok_[j] = 1;
    if (hi < 0) continue;  // seen by fixed poses only
    // Per block b of the span: Y_b = -W_b V^-1, stacked (ld x 3, column-major) so that the
    // rows of consecutive blocks are contiguous like those of S. Blocks of the span that
    // do not see the point are never read. From here on present_ and wblock_ are read
    // relative to lo.
    const int span = hi - lo + 1;
    const Eigen::Index ld = 6 * span;
    std::uint8_t* present = present_ + lo;
    const double** wblock = wblock_ + lo;
    // A landmark whose W sums are in wsum_ cannot wait in a group (the next landmark
    // reuses wsum_), nor can one with gaps in its span.
    const bool groupable = !twice && blocks == span;
    if (group > 0 && (!groupable || lo != group_lo || hi != group_hi || group == kGroup)) {
      FlushGroup(group, group_lo, group_hi);
      group = 0;
    }
    double* ys = groupable ? group_y_ + 3 * group * ld : ys_;
    const Vec3 gl = g_l_[j];
    const Mat3 minus_Vinv = -Vinv;
    for (int b = 0; b < span; ++b) {
      if (present[b] == 0) continue;
      Eigen::Map<const Mat63> Wb(wblock[b]);
      Eigen::Map<Mat63, 0, Eigen::OuterStride<>> Yb(ys + 6 * b, Eigen::OuterStride<>(ld));
      Yb.noalias() = Wb * minus_Vinv;
      rhs.segment<6>(6 * (lo + b)).noalias() -= Yb * gl;
    }
    if (groupable) {
      for (int b = 0; b < span; ++b) {
        group_w_[static_cast<std::size_t>(b) * kGroup + static_cast<std::size_t>(group)] = wblock[b];
        present[b] = 0;
      }
      group_lo = lo;
      group_hi = hi;
      ++group;
      continue;
    }
    // Runs of consecutive present blocks: no update covers a pose that does not see it.
    int num_runs = 0;
    for (int b = 0; b < span; ++b) {
      if (present[b] == 0) continue;
      if (num_runs > 0 && run_end_[num_runs - 1] == b - 1) {
        run_end_[num_runs - 1] = b;
      } else {
        run_begin_[num_runs] = b;
        run_end_[num_runs] = b;
        ++num_runs;
      }
    }
    // Lower block triangle, by block column c: S(b, c) += Y_b W_c^T for the blocks b >= c
    // of each run, which are contiguous rows of S's column-major storage. Two blocks (12
    // rows) at a time fill whole SIMD packets (6 rows would leave a half packet).
    for (int c = 0; c < span; ++c) {
      if (present[c] == 0) continue;
      const double* wc = wblock[c];
      double* scol = S_ + static_cast<Eigen::Index>(6 * (lo + c)) * n + 6 * lo;
      for (int r = 0; r < num_runs; ++r) {
        if (run_end_[r] < c) continue;
        const int e = run_end_[r];
        int b = run_begin_[r] > c ? run_begin_[r] : c;
        for (; b + 1 <= e; b += 2) AddRank3<12>(scol + 6 * b, n, ys_ + 6 * b, ld, wc, 6);
        if (b == e) AddRank3<6>(scol + 6 * b, n, ys_ + 6 * b, ld, wc, 6);
      }
    }
    for (int b = 0; b < span; ++b) present[b] = 0;
  }
  if (group > 0) FlushGroup(group, group_lo, group_hi);
  for (std::uint32_t k = 0; k < p.num_relative; ++k) {
    const RelativePoseFactor& f = p.relative[k];
    if (!f.active) continue;
    const int ba = block_[f.a], bb = block_[f.b];
    if (ba < 0 || bb < 0) continue;
    if (ba < bb) {
      S.block<6, 6>(6 * bb, 6 * ba) += rel_cross_[k].transpose();
    } else if (bb < ba) {
      S.block<6, 6>(6 * ba, 6 * bb) += rel_cross_[k];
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
      const Mat6 Jk = SE3::LeftJacobianInverse(PriorDelta(pr, p.poses, k));
      for (std::uint32_t l = 0; l < pr.num_poses; ++l) {
        const int bl = block_[pr.pose_index[l]];
        if (bl < 0 || l == k || bl > bk) continue;
        const Mat6 Jl = SE3::LeftJacobianInverse(PriorDelta(pr, p.poses, l));
        S.block<6, 6>(6 * bk, 6 * bl) += Jk.transpose() * H.block<6, 6>(Off6(k), Off6(l)) * Jl;
      }
    }
  }
}

void BaSolver::FlushGroup(int g, int lo, int hi) noexcept {
  // The group's Y_l are the 3-column groups of group_y_ (ld x 3g); group_w_ holds, per
  // block of the span, the W of each member. Lower block triangle by block column c, as
  // for a single landmark, with every block b >= c of the span present.
  const Eigen::Index n = 6 * n_blocks_;
  const int span = hi - lo + 1;
  const Eigen::Index ld = 6 * span;
  for (int c = 0; c < span; ++c) {
    const double* const* wc = group_w_ + static_cast<std::size_t>(c) * kGroup;
    double* scol = S_ + static_cast<Eigen::Index>(6 * (lo + c)) * n + 6 * lo;
    int b = c;
    for (; b + 1 < span; b += 2) AddRank3Group<12>(scol + 6 * b, n, group_y_ + 6 * b, ld, g, wc);
    if (b + 1 == span) AddRank3Group<6>(scol + 6 * b, n, group_y_ + 6 * b, ld, g, wc);
  }
}

void BaSolver::OrderLandmarks(const BaProblem& p) noexcept {
  // Counting sort of the landmarks by the span [lo, hi] of the free pose blocks that see
  // them (at this linearization), hi first and then, stably, lo: landmarks of the same
  // span become neighbours for the groups of BuildReducedSystem. Landmarks seen by no free
  // pose go last. Only the speed depends on this order, not the result's correctness.
  const std::uint32_t buckets = static_cast<std::uint32_t>(n_blocks_) + 2;
  auto span_of = [&](std::uint32_t j, int* lo, int* hi) {
    *lo = n_blocks_;
    *hi = -1;
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      if (obs_used_[a] == 0) continue;
      const int b = block_[p.observations[a].pose];
      if (b < 0) continue;
      *lo = b < *lo ? b : *lo;
      *hi = b > *hi ? b : *hi;
    }
  };
  for (int pass = 0; pass < 2; ++pass) {
    const std::uint32_t* in = pass == 0 ? nullptr : lm_tmp_;
    std::uint32_t* out = pass == 0 ? lm_tmp_ : lm_order_;
    for (std::uint32_t k = 0; k <= buckets; ++k) lm_count_[k] = 0;
    for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
      const std::uint32_t j = in == nullptr ? q : in[q];
      int lo = 0, hi = 0;
      span_of(j, &lo, &hi);
      const std::uint32_t key = static_cast<std::uint32_t>(pass == 0 ? hi + 1 : lo);
      ++lm_count_[key + 1];
    }
    for (std::uint32_t k = 0; k < buckets; ++k) lm_count_[k + 1] += lm_count_[k];
    for (std::uint32_t q = 0; q < p.num_landmarks; ++q) {
      const std::uint32_t j = in == nullptr ? q : in[q];
      int lo = 0, hi = 0;
      span_of(j, &lo, &hi);
      const std::uint32_t key = static_cast<std::uint32_t>(pass == 0 ? hi + 1 : lo);
      out[lm_count_[key]++] = j;
    }
  }
}

bool BaSolver::SolveReducedSystem(const BaProblem& p) noexcept {
  const int n = 6 * n_blocks_;
  if (n > 0) {
    // In-place Cholesky of the lower triangle (dense_cholesky.hpp): no copy, no allocation.
    if (!CholeskyLowerInPlace(S_, n, n)) return false;
    CholeskySolveInPlace(S_, n, n, rhs_);
    if (!Eigen::Map<Eigen::VectorXd>(rhs_, n).allFinite()) return false;
  }
  Eigen::Map<Eigen::VectorXd> dx(rhs_, n);
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const int b = block_[i];
    dp_[i] = b < 0 ? Vec6::Zero() : Vec6(dx.segment<6>(6 * b));
  }
  // dl_j = (V_j + mu D_j)^-1 (-g_j - sum_a W_a^T dp_a). W_a^T dp is three dot products of
  // length 6; summed elementwise first (W_a .* [dp dp dp], 18 lanes) and reduced once per
  // landmark, it is 5 packet multiply-adds per observation instead of three reductions.
  // (16 + 2 lanes: an 18-element Eigen array would be vectorized 2 wide only.)
  using Array16 = Eigen::Array<double, 16, 1>;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    for (int c = 0; c < 3; ++c) dp3_[i].segment<6>(6 * c) = dp_[i].array();
  }
  const BaObservation* const observations = p.observations;
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (lm_ok_[j] == 0) continue;
    Array16 acc = Array16::Zero();
    Eigen::Array2d acc2 = Eigen::Array2d::Zero();
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      if (obs_used_[a] == 0) continue;
      const std::uint32_t pose = observations[a].pose;
      if (block_[pose] < 0) continue;  // W_ is not written for fixed poses
      const double* w = W_[a].data();
      acc += Eigen::Map<const Array16>(w) * dp3_[pose].head<16>();
      acc2 += Eigen::Map<const Eigen::Array2d>(w + 16) * dp3_[pose].tail<2>();
    }
    const Vec3 t(-g_l_[j](0) - acc.segment<6>(0).sum(), -g_l_[j](1) - acc.segment<6>(6).sum(),
                 -g_l_[j](2) - (acc.segment<4>(12).sum() + acc2.sum()));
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
    for (int d = 0; d < 6; ++d) dDd += Clamp(U_[i](d, d), min_diagonal_, max_diagonal_) * dp_[i](d) * dp_[i](d);
    gd += g_p_[i].dot(dp_[i]);
  }
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (lm_ok_[j] == 0) continue;
    for (int d = 0; d < 3; ++d) dDd += Clamp(V_[j](d, d), min_diagonal_, max_diagonal_) * dl_[j](d) * dl_[j](d);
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

Status BaSolver::OrderByPose(const BaProblem& p) noexcept {
  // Counting sort of the observations by pose (stable: within a pose, observation order).
  for (std::uint32_t i = 0; i <= p.num_poses; ++i) slot_begin_[i] = 0;
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    if (p.landmark_begin[j] > p.landmark_begin[j + 1] || p.landmark_begin[j + 1] > p.num_observations) {
      return Status(StatusCode::kInvalidArgument, "landmark_begin is not a partition of the observations");
    }
  }
  for (std::uint32_t a = 0; a < p.num_observations; ++a) {
    const std::uint32_t pose = p.observations[a].pose;
    if (pose >= p.num_poses) return Status(StatusCode::kInvalidArgument, "observation of a pose out of range");
    ++slot_begin_[pose + 1];
  }
  for (std::uint32_t i = 0; i < p.num_poses; ++i) {
    const std::uint32_t padded = (slot_begin_[i + 1] + kLanes - 1) / kLanes * kLanes;
    slot_begin_[i + 1] = slot_begin_[i] + padded;
  }
  for (std::uint32_t s = 0; s < slot_begin_[p.num_poses]; ++s) slot_obs_[s] = kNoObservation;
  for (std::uint32_t i = 0; i < p.num_poses; ++i) slot_fill_[i] = slot_begin_[i];
  for (std::uint32_t j = 0; j < p.num_landmarks; ++j) {
    for (std::uint32_t a = p.landmark_begin[j]; a < p.landmark_begin[j + 1]; ++a) {
      const std::uint32_t s = slot_fill_[p.observations[a].pose]++;
      slot_obs_[s] = a;
      slot_landmark_[s] = j;
    }
  }
  return Status::Ok();
}

bool BaSolver::ComputeStep(BaProblem* problem, double mu) noexcept {
  if (!AssignBlocks(*problem).ok() || !OrderByPose(*problem).ok()) return false;
  double cost = 0.0;
  if (!Linearize(*problem, &cost)) return false;
  OrderLandmarks(*problem);
  BuildReducedSystem(*problem, mu);
  return SolveReducedSystem(*problem);
}

SolverSummary BaSolver::Solve(BaProblem* problem, const SolverOptions& o) noexcept {
  SolverSummary sum;
  BaProblem& p = *problem;
  min_diagonal_ = o.min_diagonal;
  max_diagonal_ = o.max_diagonal;
  sum.status = AssignBlocks(p);
  if (sum.status.ok()) sum.status = OrderByPose(p);
  if (!sum.status.ok()) {
    sum.termination = Termination::kRefused;
    return sum;
  }
  double cost = 0.0;
  if (!Linearize(p, &cost)) {
    sum.status = Status(StatusCode::kNumericalFailure, "initial cost is not finite");
    sum.termination = Termination::kRefused;
    return sum;
  }
  for (std::uint32_t a = 0; a < p.num_observations; ++a) sum.skipped_observations += obs_used_[a] == 0;
  OrderLandmarks(p);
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
    const bool valid = CandidateCost(p, cand_poses_, cand_landmarks_, &new_cost);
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
