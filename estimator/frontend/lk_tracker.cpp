#include "estimator/frontend/lk_tracker.hpp"

#include <cmath>

namespace swba::frontend {
namespace {

// Samples a (n x n) patch centred on (x, y) with bilinear weights shared by all pixels.
// Returns false when a tap would fall outside the image.
template <int N>
bool SamplePatch(const ImageView& img, float x, float y, float* out) noexcept {
  constexpr int kHalf = N / 2;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx) - kHalf, y0 = static_cast<int>(fy) - kHalf;
  if (x0 < 0 || y0 < 0 || x0 + N >= img.width || y0 + N >= img.height) return false;
  const float ax = x - fx, ay = y - fy;
  const float w00 = (1.0f - ax) * (1.0f - ay), w01 = ax * (1.0f - ay);
  const float w10 = (1.0f - ax) * ay, w11 = ax * ay;
  for (int r = 0; r < N; ++r) {
    const std::uint8_t* a = img.Row(y0 + r) + x0;
    const std::uint8_t* b = a + img.stride;
    float* o = out + r * N;
    for (int c = 0; c < N; ++c) {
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
  constexpr int kN = kLkPatch;
  constexpr int kBig = kN + 2;  // one extra pixel each side for central differences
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
    float t[kN * kN], jx[kN * kN], jy[kN * kN];
    float hxx = 0.0f, hxy = 0.0f, hyy = 0.0f, t_mean = 0.0f;
    for (int r = 0; r < kN; ++r) {
      for (int c = 0; c < kN; ++c) {
        const int i = r * kN + c;
        const float* b = big + (r + 1) * kBig + (c + 1);
        t[i] = b[0];
        jx[i] = 0.5f * (b[1] - b[-1]);
        jy[i] = 0.5f * (b[kBig] - b[-kBig]);
        hxx += jx[i] * jx[i];
        hxy += jx[i] * jy[i];
        hyy += jy[i] * jy[i];
        t_mean += t[i];
      }
    }
    t_mean /= static_cast<float>(kN * kN);
    const float det = hxx * hyy - hxy * hxy;
    const float half_tr = 0.5f * (hxx + hyy);
    const float min_eig = half_tr - std::sqrt(std::fmax(half_tr * half_tr - det, 0.0f));
    if (!(min_eig > params.min_eigen * static_cast<float>(kN * kN))) {
      if (l == 0) return LkOutcome::kLowTexture;
      continue;
    }
    const float inv_det = 1.0f / det;
    for (int it = 0; it < params.max_iterations; ++it) {
      ++*work;
      float w[kN * kN];
      if (!SamplePatch<kN>(target, px + dx, py + dy, w)) {
        if (l == 0) return LkOutcome::kOutOfImage;
        break;
      }
      float w_mean = 0.0f;
      for (int i = 0; i < kN * kN; ++i) w_mean += w[i];
      w_mean /= static_cast<float>(kN * kN);
      const float bias = w_mean - t_mean;
      float bx = 0.0f, by = 0.0f, abs_sum = 0.0f;
      for (int i = 0; i < kN * kN; ++i) {
        const float e = w[i] - t[i] - bias;
        bx += jx[i] * e;
        by += jy[i] * e;
        abs_sum += std::fabs(e);
      }
      last_mean_abs = abs_sum / static_cast<float>(kN * kN);
      // Inverse compositional update for a translation: p <- p - H^-1 b.
      const float ux = inv_det * (hyy * bx - hxy * by);
      const float uy = inv_det * (hxx * by - hxy * bx);
      dx -= ux;
      dy -= uy;
      if (!std::isfinite(dx) || !std::isfinite(dy)) return LkOutcome::kDiverged;
      if (ux * ux + uy * uy < params.epsilon_px * params.epsilon_px) break;
    }
  }
  if (!(last_mean_abs <= params.max_residual)) return LkOutcome::kDiverged;
  *out_x = x + dx;
  *out_y = y + dy;
  return LkOutcome::kOk;
}

}  // namespace swba::frontend
