// SIMD lanes of the solver's linearization and candidate cost: four observations of one
// pose at a time, one per lane (solver internals; docs/solver_performance.md,
// "Linearization pose by pose, four observations per vector").
//
// The lane type is a GCC/Clang vector of four doubles, which the compiler maps onto one AVX
// register, two SSE/NEON registers or four scalars. (Eigen's Array4d expressions in the
// linearization loop were left as out-of-line assignment calls by the inliner.) It is passed
// by reference only: by value its ABI depends on whether AVX is enabled (-Wpsabi).
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include "estimator/ba/robust_loss.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/types.hpp"

namespace swba::internal {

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

}  // namespace swba::internal
