#include "estimator/frontend/lk_tracker.hpp"

#include <cmath>
#include <cstring>

#if defined(__ARM_NEON)
#include <arm_neon.h>
#elif defined(__SSE4_1__)
#include <smmintrin.h>
#endif

namespace swba::frontend {
namespace {

// Four floats as one SIMD register (GCC/Clang vector extensions: NEON on ARM, SSE on
// x86). The arithmetic is the same on every target; only sums change order against a
// pixel-by-pixel loop (see Sum4 below).
#if defined(__ARM_NEON)
using F4 = float32x4_t;
#else
typedef float F4 __attribute__((vector_size(16)));
#endif
typedef std::uint32_t U32x4 __attribute__((vector_size(16)));

inline F4 Load4(const float* p) noexcept {
  F4 v;
  std::memcpy(&v, p, sizeof(v));
  return v;
}
inline void Store4(float* p, F4 v) noexcept { std::memcpy(p, &v, sizeof(v)); }
// Eight bytes p[0..7] as two float vectors (exact: integers below 2^24). The generic
// vector conversion of bytes is lowered lane by lane, hence the widening intrinsics.
inline void LoadBytes8(const std::uint8_t* p, F4* lo, F4* hi) noexcept {
#if defined(__ARM_NEON)
  const uint16x8_t h = vmovl_u8(vld1_u8(p));
  *lo = vcvtq_f32_u32(vmovl_u16(vget_low_u16(h)));
  *hi = vcvtq_f32_u32(vmovl_u16(vget_high_u16(h)));
#elif defined(__SSE4_1__)
  const __m128i b = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
  const __m128 l = _mm_cvtepi32_ps(_mm_cvtepu8_epi32(b));
  const __m128 u = _mm_cvtepi32_ps(_mm_cvtepu8_epi32(_mm_srli_si128(b, 4)));
  std::memcpy(lo, &l, sizeof(*lo));
  std::memcpy(hi, &u, sizeof(*hi));
#else
  *lo = F4{static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]),
           static_cast<float>(p[3])};
  *hi = F4{static_cast<float>(p[4]), static_cast<float>(p[5]), static_cast<float>(p[6]),
           static_cast<float>(p[7])};
#endif
}
inline F4 Abs4(F4 v) noexcept {
  U32x4 u;
  std::memcpy(&u, &v, sizeof(u));
  u &= 0x7fffffffu;  // clears the sign bit: fabs, lane by lane
  std::memcpy(&v, &u, sizeof(v));
  return v;
}
inline F4 Splat4(float x) noexcept { return F4{x, x, x, x}; }
// The lanes' sum in a fixed order, the same on every target: deterministic.
inline float Sum4(F4 v) noexcept { return (v[0] + v[1]) + (v[2] + v[3]); }

// Pixels of a patch row handled as whole vectors; the rest (N % 4) one by one.
template <int N>
constexpr int kVecCols = N / 4 * 4;

// Samples a (n x n) patch centred on (x, y) with bilinear weights shared by all pixels.
// Returns false when a tap would fall outside the image.
template <int N>
bool SamplePatch(const ImageView& img, float x, float y, float* __restrict out) noexcept {
  constexpr int kHalf = N / 2;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx) - kHalf, y0 = static_cast<int>(fy) - kHalf;
  if (x0 < 0 || y0 < 0 || x0 + N >= img.width || y0 + N >= img.height) return false;
  const float ax = x - fx, ay = y - fy;
  const float w00 = (1.0f - ax) * (1.0f - ay), w01 = ax * (1.0f - ay);
  const float w10 = (1.0f - ax) * ay, w11 = ax * ay;
  const F4 v00 = Splat4(w00), v01 = Splat4(w01), v10 = Splat4(w10), v11 = Splat4(w11);
  for (int r = 0; r < N; ++r) {
    const std::uint8_t* a = img.Row(y0 + r) + x0;
    const std::uint8_t* b = a + img.stride;
    float* o = out + r * N;
    // Columns c .. c + 8 of both rows: inside the bounds checked above (x0 + N < width).
    for (int c = 0; c + 8 <= N; c += 8) {
      F4 a0l, a0h, a1l, a1h, b0l, b0h, b1l, b1h;
      LoadBytes8(a + c, &a0l, &a0h);
      LoadBytes8(a + c + 1, &a1l, &a1h);
      LoadBytes8(b + c, &b0l, &b0h);
      LoadBytes8(b + c + 1, &b1l, &b1h);
      Store4(o + c, v00 * a0l + v01 * a1l + v10 * b0l + v11 * b1l);
      Store4(o + c + 4, v00 * a0h + v01 * a1h + v10 * b0h + v11 * b1h);
    }
    for (int c = N / 8 * 8; c < N; ++c) {
      o[c] = w00 * static_cast<float>(a[c]) + w01 * static_cast<float>(a[c + 1]) +
             w10 * static_cast<float>(b[c]) + w11 * static_cast<float>(b[c + 1]);
    }
  }
  return true;
}

// Samples an (n x n) patch centred on (x, y) at `step` pixel spacing (one bilinear weight
// set per tap). Returns false when a tap would fall outside the image.
template <int N>
bool SamplePatchStep(const ImageView& img, float x, float y, float step, float* out) noexcept {
  constexpr int kHalf = N / 2;
  const float x_lo = x - static_cast<float>(kHalf) * step,
              y_lo = y - static_cast<float>(kHalf) * step;
  const float x_hi = x + static_cast<float>(kHalf) * step,
              y_hi = y + static_cast<float>(kHalf) * step;
  if (!(x_lo >= 0.0f && y_lo >= 0.0f && x_hi < static_cast<float>(img.width - 1) &&
        y_hi < static_cast<float>(img.height - 1))) {
    return false;
  }
  constexpr std::size_t kTaps = static_cast<std::size_t>(N);
  float ax[kTaps];
  int ix[kTaps];
  for (int c = 0; c < N; ++c) {
    const float sx = x + static_cast<float>(c - kHalf) * step;
    const float fx = std::floor(sx);
    ix[c] = static_cast<int>(fx);
    ax[c] = sx - fx;
  }
  for (int r = 0; r < N; ++r) {
    const float sy = y + static_cast<float>(r - kHalf) * step;
    const float fy = std::floor(sy), ay = sy - fy;
    const std::uint8_t* a = img.Row(static_cast<int>(fy));
    const std::uint8_t* b = a + img.stride;
    float* o = out + r * N;
    for (int c = 0; c < N; ++c) {
      const std::uint8_t* pa = a + ix[c];
      const std::uint8_t* pb = b + ix[c];
      const float top = static_cast<float>(pa[0]) +
                        ax[c] * (static_cast<float>(pa[1]) - static_cast<float>(pa[0]));
      const float bot = static_cast<float>(pb[0]) +
                        ax[c] * (static_cast<float>(pb[1]) - static_cast<float>(pb[0]));
      o[c] = top + ay * (bot - top);
    }
  }
  return true;
}

constexpr int kN = kLkPatch;
constexpr int kBig = kN + 2;  // one extra pixel each side for central differences
constexpr int kPx = kN * kN;
constexpr int kPxVec = kPx / 4 * 4;  // pixels summed as whole vectors; the rest one by one

// The template of one level: its pixels, central-difference gradients, the sums of the
// 2x2 Hessian [grey^2/px^2] and the mean [grey].
struct LkTemplate {
  float t[kPx], jx[kPx], jy[kPx];
  float hxx = 0.0f, hxy = 0.0f, hyy = 0.0f, mean = 0.0f;
};

// Builds the template from the (kN + 2)^2 sample `big`. Each sum runs as four lane sums
// over the pixels i = 4j + lane (one register each), combined by Sum4, then the leftover
// pixels: a fixed order, so the result is the same on every run and target.
inline void BuildTemplate(const float* __restrict big, LkTemplate* __restrict tp) noexcept {
  for (int r = 0; r < kN; ++r) {
    const float* b = big + (r + 1) * kBig + 1;
    float* t = tp->t + r * kN;
    float* jx = tp->jx + r * kN;
    float* jy = tp->jy + r * kN;
    for (int c = 0; c < kVecCols<kN>; c += 4) {
      Store4(t + c, Load4(b + c));
      Store4(jx + c, 0.5f * (Load4(b + c + 1) - Load4(b + c - 1)));
      Store4(jy + c, 0.5f * (Load4(b + c + kBig) - Load4(b + c - kBig)));
    }
    for (int c = kVecCols<kN>; c < kN; ++c) {
      t[c] = b[c];
      jx[c] = 0.5f * (b[c + 1] - b[c - 1]);
      jy[c] = 0.5f * (b[c + kBig] - b[c - kBig]);
    }
  }
  F4 sxx = {}, sxy = {}, syy = {}, st = {};
  for (int i = 0; i < kPxVec; i += 4) {
    const F4 jx = Load4(tp->jx + i), jy = Load4(tp->jy + i);
    sxx += jx * jx;
    sxy += jx * jy;
    syy += jy * jy;
    st += Load4(tp->t + i);
  }
  float hxx = Sum4(sxx), hxy = Sum4(sxy), hyy = Sum4(syy), sum_t = Sum4(st);
  for (int i = kPxVec; i < kPx; ++i) {
    hxx += tp->jx[i] * tp->jx[i];
    hxy += tp->jx[i] * tp->jy[i];
    hyy += tp->jy[i] * tp->jy[i];
    sum_t += tp->t[i];
  }
  tp->hxx = hxx;
  tp->hxy = hxy;
  tp->hyy = hyy;
  tp->mean = sum_t / static_cast<float>(kPx);
}

// The steepest-descent sums b = sum J e of the warped patch `w` against the template, with
// the brightness offset (mean difference) taken out of e = w - t - bias, and the mean |e|
// [grey]. Sums in the order of BuildTemplate.
inline void LkResidual(const LkTemplate& tp, const float* __restrict w, float* bx, float* by,
                       float* mean_abs) noexcept {
  F4 sw = {};
  for (int i = 0; i < kPxVec; i += 4) sw += Load4(w + i);
  float w_sum = Sum4(sw);
  for (int i = kPxVec; i < kPx; ++i) w_sum += w[i];
  const float bias = w_sum / static_cast<float>(kPx) - tp.mean;
  const F4 vbias = Splat4(bias);
  F4 sx = {}, sy = {}, sa = {};
  for (int i = 0; i < kPxVec; i += 4) {
    const F4 e = Load4(w + i) - Load4(tp.t + i) - vbias;
    sx += Load4(tp.jx + i) * e;
    sy += Load4(tp.jy + i) * e;
    sa += Abs4(e);
  }
  float sum_x = Sum4(sx), sum_y = Sum4(sy), sum_abs = Sum4(sa);
  for (int i = kPxVec; i < kPx; ++i) {
    const float e = w[i] - tp.t[i] - bias;
    sum_x += tp.jx[i] * e;
    sum_y += tp.jy[i] * e;
    sum_abs += std::fabs(e);
  }
  *bx = sum_x;
  *by = sum_y;
  *mean_abs = sum_abs / static_cast<float>(kPx);
}

// Whether the template's Hessian has a usable smallest eigenvalue; its determinant.
inline bool Textured(const LkTemplate& tp, const LkParams& params, float* det) noexcept {
  const float hxx = tp.hxx, hxy = tp.hxy, hyy = tp.hyy;
  *det = hxx * hyy - hxy * hxy;
  const float half_tr = 0.5f * (hxx + hyy);
  const float min_eig = half_tr - std::sqrt(std::fmax(half_tr * half_tr - *det, 0.0f));
  return min_eig > params.min_eigen * static_cast<float>(kPx);
}

enum class Iterated : std::uint8_t { kDone, kOutOfImage, kDiverged };

// The inverse-compositional iterations of one level from the displacement (dx, dy) of the
// level's point (px, py): p <- p - H^-1 b until the update is below epsilon_px.
inline Iterated Iterate(const LkTemplate& tp, float det, const ImageView& target, float px,
                        float py, const LkParams& params, float* dx, float* dy,
                        float* last_mean_abs, int* work) noexcept {
  const float hxx = tp.hxx, hxy = tp.hxy, hyy = tp.hyy;
  const float inv_det = 1.0f / det;
  for (int it = 0; it < params.max_iterations; ++it) {
    ++*work;
    float w[kPx];
    if (!SamplePatch<kN>(target, px + *dx, py + *dy, w)) return Iterated::kOutOfImage;
    float bx = 0.0f, by = 0.0f;
    LkResidual(tp, w, &bx, &by, last_mean_abs);
    const float ux = inv_det * (hyy * bx - hxy * by);
    const float uy = inv_det * (hxx * by - hxy * bx);
    *dx -= ux;
    *dy -= uy;
    if (!std::isfinite(*dx) || !std::isfinite(*dy)) return Iterated::kDiverged;
    if (ux * ux + uy * uy < params.epsilon_px * params.epsilon_px) break;
  }
  return Iterated::kDone;
}

}  // namespace

LkOutcome TrackPoint(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                     float gx, float gy, const LkParams& params, float* out_x,
                     float* out_y) noexcept {
  return TrackPointScaled(from, to, x, y, gx, gy, 1.0f, params, out_x, out_y);
}

LkOutcome TrackPointScaled(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                           float gx, float gy, float scale, const LkParams& params, float* out_x,
                           float* out_y) noexcept {
  int work = 0;
  return TrackPointScaled(from, to, x, y, gx, gy, scale, params, out_x, out_y, &work);
}

LkOutcome TrackPointScaled(const ImagePyramid& from, const ImagePyramid& to, float x, float y,
                           float gx, float gy, float scale, const LkParams& params, float* out_x,
                           float* out_y, int* work) noexcept {
  if (!std::isfinite(scale)) scale = 1.0f;
  scale = std::fmin(std::fmax(scale, kLkMinScale), kLkMaxScale);
  const bool scaled = scale != 1.0f;
  const float step = 1.0f / scale;  // template spacing in `from` [px of that level]
  int levels = params.levels;
  if (levels > from.levels()) levels = from.levels();
  if (levels > to.levels()) levels = to.levels();
  // Displacement at the current level, propagated down (d_{l-1} = 2 d_l).
  float dx = 0.0f, dy = 0.0f;
  const float init_dx = gx - x, init_dy = gy - y;
  float last_mean_abs = 0.0f;
  for (int l = levels - 1; l >= 0; --l) {
    const float to_level = 1.0f / static_cast<float>(1 << l);
    if (l == levels - 1) {
      dx = init_dx * to_level;
      dy = init_dy * to_level;
    } else {
      dx *= 2.0f;
      dy *= 2.0f;
    }
    const ImageView tmpl_img = from.Level(l).View();
    const ImageView target = to.Level(l).View();
    const float px = ToLevel(x, l), py = ToLevel(y, l);
    float big[kBig * kBig];
    // A coarse level where the patch does not fit is skipped (points near the border
    // still track at the finer levels); only level 0 must fit.
    const bool fits = scaled ? SamplePatchStep<kBig>(tmpl_img, px, py, step, big)
                             : SamplePatch<kBig>(tmpl_img, px, py, big);
    if (!fits) {
      if (l == 0) return LkOutcome::kOutOfImage;
      continue;
    }
    ++*work;  // the template, its gradients and Hessian: about one iteration's pixel work
    LkTemplate tp;
    BuildTemplate(big, &tp);
    float det = 0.0f;
    if (!Textured(tp, params, &det)) {
      if (l == 0) return LkOutcome::kLowTexture;
      continue;
    }
    const Iterated r = Iterate(tp, det, target, px, py, params, &dx, &dy, &last_mean_abs, work);
    if (r == Iterated::kDiverged) return LkOutcome::kDiverged;
    if (r == Iterated::kOutOfImage && l == 0) return LkOutcome::kOutOfImage;
  }
  if (!(last_mean_abs <= params.max_residual)) return LkOutcome::kDiverged;
  *out_x = x + dx;
  *out_y = y + dy;
  return LkOutcome::kOk;
}

bool MakeLkAnchor(const ImageView& img, float x, float y, LkAnchor* anchor) noexcept {
  // The block holds every pixel SamplePatch<kBig> reads for (x, y): columns and rows
  // floor(x) - kBig / 2 .. floor(x) - kBig / 2 + kBig (its bounds test, one pixel wider).
  anchor->valid = false;
  if (!std::isfinite(x) || !std::isfinite(y)) return false;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx) - kBig / 2, y0 = static_cast<int>(fy) - kBig / 2;
  if (x0 < 0 || y0 < 0 || x0 + kBig >= img.width || y0 + kBig >= img.height) return false;
  for (int r = 0; r < kLkAnchorBlock; ++r) {
    std::memcpy(anchor->px + r * kLkAnchorBlock, img.Row(y0 + r) + x0,
                static_cast<std::size_t>(kLkAnchorBlock));
  }
  anchor->fx = x - fx;
  anchor->fy = y - fy;
  anchor->valid = true;
  return true;
}

LkOutcome RefineToAnchor(const LkAnchor& anchor, const ImageView& to, float gx, float gy,
                         const LkParams& params, float* out_x, float* out_y, int* work) noexcept {
  static_assert(kLkAnchorBlock == kBig + 1, "the block is SamplePatch<kBig>'s footprint");
  if (!anchor.valid) return LkOutcome::kOutOfImage;
  ImageView block;
  block.data = anchor.px;
  block.width = block.height = block.stride = kLkAnchorBlock;
  float big[kBig * kBig];
  const float c = static_cast<float>(kBig / 2);
  if (!SamplePatch<kBig>(block, c + anchor.fx, c + anchor.fy, big)) return LkOutcome::kOutOfImage;
  ++*work;
  LkTemplate tp;
  BuildTemplate(big, &tp);
  float det = 0.0f;
  if (!Textured(tp, params, &det)) return LkOutcome::kLowTexture;
  // Started within the chained LK's error of the answer, the refinement runs to a tenth of
  // the tracking's stop (one step from 0.03 px leaves a few thousandths of a pixel, the
  // size of the error it removes).
  LkParams fine = params;
  fine.epsilon_px = 0.1f * params.epsilon_px;
  float dx = 0.0f, dy = 0.0f, mean_abs = 0.0f;
  const Iterated r = Iterate(tp, det, to, gx, gy, fine, &dx, &dy, &mean_abs, work);
  if (r == Iterated::kOutOfImage) return LkOutcome::kOutOfImage;
  if (r == Iterated::kDiverged || !(mean_abs <= params.max_residual)) return LkOutcome::kDiverged;
  *out_x = gx + dx;
  *out_y = gy + dy;
  return LkOutcome::kOk;
}

}  // namespace swba::frontend
