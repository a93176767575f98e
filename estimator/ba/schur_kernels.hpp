// The block kernels of the Schur complement build (solver internals; the derivation is at
// the top of reduced_system.cpp, the measurements in docs/solver_performance.md).
#pragma once

#include <Eigen/Core>

#include <cstddef>

namespace swba::internal {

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

}  // namespace swba::internal
