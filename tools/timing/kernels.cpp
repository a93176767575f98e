// Calibration micro-kernels (kernels.hpp). Each loop below mirrors the named front-end
// function on its longest path; keep them in step when those loops change.
#include "kernels.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

namespace swba::timing {

volatile double g_kernel_sink = 0.0;

namespace {

void Noise(std::vector<std::uint8_t>* img, std::size_t n, std::uint64_t seed) {
  img->resize(n);
  std::mt19937_64 rng(seed);
  for (auto& p : *img) p = static_cast<std::uint8_t>(rng() & 0xff);
}

// Smooth 2x2-block texture with noise, like the tool's synthetic frames (FAST and LK see
// real gradients, not white noise).
void Texture(std::vector<std::uint8_t>* img, int w, int h, std::uint64_t seed) {
  img->resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::mt19937_64 rng(seed);
  std::vector<int> blocks(static_cast<std::size_t>((w / 2 + 1) * (h / 2 + 1)));
  for (int& b : blocks) b = static_cast<int>(rng() % 256);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int b = blocks[static_cast<std::size_t>((y / 2) * (w / 2 + 1) + x / 2)];
      const int n = static_cast<int>(rng() % 33) - 16;
      (*img)[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(std::clamp(b + n, 0, 255));
    }
  }
}

constexpr int kCircle[16][2] = {{0, -3}, {1, -3}, {2, -2}, {3, -1}, {3, 0},  {3, 1},
                                {2, 2},  {1, 3},  {0, 3},  {-1, 3}, {-2, 2}, {-3, 1},
                                {-3, 0}, {-3, -1}, {-2, -2}, {-1, -3}};

inline bool Arc9(std::uint32_t mask) {
  const std::uint32_t m = mask | (mask << 16);
  std::uint32_t r = m;
  for (int i = 0; i < 8; ++i) r &= (m >> (i + 1));
  return r != 0;
}

// image_ops.cpp FastScoreInline without its two early rejections and with both arc tests
// (the path of a pixel that passes the compass tests, is not a bright corner and is
// scored as a dark one).
inline int FastFull(const std::uint8_t* c, int s, int threshold) {
  const int v = c[0];
  const int hi = v + threshold, lo = v - threshold;
  const int p0 = c[-3 * s], p8 = c[3 * s], p4 = c[3], p12 = c[-3];
  const int n_hi = (p0 > hi) + (p4 > hi) + (p8 > hi) + (p12 > hi);
  const int n_lo = (p0 < lo) + (p4 < lo) + (p8 < lo) + (p12 < lo);
  std::uint32_t bright = 0, dark = 0;
  int p[16];
  for (int i = 0; i < 16; ++i) {
    p[i] = c[kCircle[i][1] * s + kCircle[i][0]];
    if (p[i] > hi) bright |= 1u << i;
    if (p[i] < lo) dark |= 1u << i;
  }
  const bool b9 = Arc9(bright);
  const bool d9 = Arc9(dark);
  const std::uint32_t sel = b9 ? bright : dark;
  const int ref = b9 ? hi : lo, sign = b9 ? 1 : -1;
  int score = 0;
  for (int i = 0; i < 16; ++i) {
    if ((sel >> i) & 1u) score += sign * (p[i] - ref);
  }
  if (n_hi + n_lo > 8) return -1;  // never: the compass counts of the early rejection
  return (b9 || d9) ? score + 1 : 0;
}

// lk_tracker.cpp SamplePatch.
template <int N>
inline void Sample(const std::uint8_t* img, int stride, float x, float y, float* out) {
  constexpr int kHalf = N / 2;
  const float fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx) - kHalf, y0 = static_cast<int>(fy) - kHalf;
  const float ax = x - fx, ay = y - fy;
  const float w00 = (1.0f - ax) * (1.0f - ay), w01 = ax * (1.0f - ay);
  const float w10 = (1.0f - ax) * ay, w11 = ax * ay;
  for (int r = 0; r < N; ++r) {
    const std::uint8_t* a = img + static_cast<std::ptrdiff_t>((y0 + r) * stride + x0);
    const std::uint8_t* b = a + stride;
    float* o = out + r * N;
    for (int c = 0; c < N; ++c) {
      o[c] = w00 * static_cast<float>(a[c]) + w01 * static_cast<float>(a[c + 1]) +
             w10 * static_cast<float>(b[c]) + w11 * static_cast<float>(b[c + 1]);
    }
  }
}

// lk_tracker.cpp TrackPoint, every level and every iteration (epsilon 0, no failure).
template <int kN>
float LkCall(const std::uint8_t* const* from, const std::uint8_t* const* to, const int* widths,
             const int* heights, int levels, int iterations, float x, float y, float gx, float gy) {
  constexpr int kBig = kN + 2;
  float dx = 0.0f, dy = 0.0f, last = 0.0f;
  for (int l = levels - 1; l >= 0; --l) {
    const float scale = 1.0f / static_cast<float>(1 << l);
    if (l == levels - 1) {
      dx = (gx - x) * scale;
      dy = (gy - y) * scale;
    } else {
      dx *= 2.0f;
      dy *= 2.0f;
    }
    const float px = (x + 0.5f) * scale - 0.5f, py = (y + 0.5f) * scale - 0.5f;
    float big[kBig * kBig];
    Sample<kBig>(from[l], widths[l], px, py, big);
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
    if (!(min_eig > -1.0f)) return -2.0f;  // never: the eigenvalue test
    const float inv_det = 1.0f / (det + 1e-3f);
    for (int it = 0; it < iterations; ++it) {
      float w[kN * kN];
      // Keep the probe inside the level (the real code fails instead; same work).
      const float qx = std::clamp(px + dx, static_cast<float>(kN), static_cast<float>(widths[l] - kN - 2));
      const float qy = std::clamp(py + dy, static_cast<float>(kN), static_cast<float>(heights[l] - kN - 2));
      Sample<kN>(to[l], widths[l], qx, qy, w);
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
      last = abs_sum / static_cast<float>(kN * kN);
      const float ux = inv_det * (hyy * bx - hxy * by);
      const float uy = inv_det * (hxx * by - hxy * bx);
      dx -= std::clamp(ux, -0.5f, 0.5f);
      dy -= std::clamp(uy, -0.5f, 0.5f);
      if (!std::isfinite(dx) || !std::isfinite(dy)) return -1.0f;
      if (ux * ux + uy * uy < 0.0f) break;  // epsilon 0: never
    }
  }
  return last + dx + dy;
}

}  // namespace

void FrontendKernels::Init(int width, int height, int levels, int lk_iterations, int lk_patch,
                           int stereo_half, int max_disparity, int shift_radius, int shift_stride) {
  w_ = width;
  h_ = height;
  levels_ = levels;
  lk_iterations_ = lk_iterations;
  lk_patch_ = lk_patch;
  half_ = stereo_half;
  max_d_ = max_disparity;
  shift_r_ = shift_radius;
  shift_stride_ = shift_stride;
  const std::size_t n = static_cast<std::size_t>(w_) * static_cast<std::size_t>(h_);
  // Remap: a smooth table like a real distortion + rectification map (every pixel valid:
  // the longest path), source images of the same size.
  for (int i = 0; i < 2; ++i) {
    Texture(&src_[i], w_, h_, 40 + static_cast<std::uint64_t>(i));
    dst_[i].assign(n, 0);
  }
  tap_.resize(n);
  frac_.resize(n);
  const double cx = 0.5 * w_, cy = 0.5 * h_;
  for (int v = 0; v < h_; ++v) {
    for (int u = 0; u < w_; ++u) {
      const double xn = (u - cx) / cx, yn = (v - cy) / cx, r2 = xn * xn + yn * yn;
      double xs = cx + (u - cx) * (0.92 + 0.05 * r2) + 2.0, ys = cy + (v - cy) * (0.92 + 0.05 * r2) - 1.5;
      xs = std::clamp(xs, 0.0, w_ - 2.0);
      ys = std::clamp(ys, 0.0, h_ - 2.0);
      const int x0 = static_cast<int>(xs), y0 = static_cast<int>(ys);
      const int ax = static_cast<int>((xs - x0) * 255.0), ay = static_cast<int>((ys - y0) * 255.0);
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w_) + static_cast<std::size_t>(u);
      tap_[i] = y0 * w_ + x0;
      frac_[i] = static_cast<std::uint16_t>((ax << 8) | ay);
    }
  }
  // Two pyramids of textured images, the second shifted.
  level_offset_.assign(static_cast<std::size_t>(levels_) + 1, 0);
  for (int l = 0; l < levels_; ++l) {
    level_offset_[static_cast<std::size_t>(l) + 1] =
        level_offset_[static_cast<std::size_t>(l)] + (w_ >> l) * (h_ >> l);
  }
  for (int k = 0; k < 2; ++k) {
    std::vector<std::uint8_t> base;
    Texture(&base, w_, h_, 60 + static_cast<std::uint64_t>(k));
    pyr_[k].assign(static_cast<std::size_t>(level_offset_.back()), 0);
    std::memcpy(pyr_[k].data(), base.data(), n);
    for (int l = 1; l < levels_; ++l) {
      const int sw = w_ >> (l - 1), dw = w_ >> l, dh = h_ >> l;
      const std::uint8_t* s = pyr_[k].data() + level_offset_[static_cast<std::size_t>(l) - 1];
      std::uint8_t* d = pyr_[k].data() + level_offset_[static_cast<std::size_t>(l)];
      for (int y = 0; y < dh; ++y) {
        for (int x = 0; x < dw; ++x) {
          const int sum = s[2 * y * sw + 2 * x] + s[2 * y * sw + 2 * x + 1] + s[(2 * y + 1) * sw + 2 * x] +
                          s[(2 * y + 1) * sw + 2 * x + 1];
          d[y * dw + x] = static_cast<std::uint8_t>((sum + 2) >> 2);
        }
      }
    }
  }
  mask_.assign(n, 0);
  for (int y = 3; y < h_ - 3; ++y) {
    for (int x = 3; x < w_ - 3; ++x) mask_[static_cast<std::size_t>(y * w_ + x)] = 1;
  }
  scores_.assign(1024, 0.0f);
}

KernelRep FrontendKernels::Remap(NowFn now) {
  // rectifier.cpp RemapTable::Apply, dense source, both images.
  const std::int64_t t0 = now();
  for (int k = 0; k < 2; ++k) {
    const std::uint8_t* src = src_[k].data();
    const int stride = w_;
    for (int v = 0; v < h_; ++v) {
      std::uint8_t* out = dst_[k].data() + static_cast<std::ptrdiff_t>(v) * w_;
      const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(w_);
      const std::int32_t* tr = tap_.data() + row;
      const std::uint16_t* fr = frac_.data() + row;
      for (int u = 0; u < w_; ++u) {
        const std::int32_t tap = tr[u];
        if (tap < 0) {
          out[u] = 0;
          continue;
        }
        const std::uint8_t* p = src + tap;
        const int ax = fr[u] >> 8, ay = fr[u] & 0xff;
        const int top = p[0] * (256 - ax) + p[1] * ax;
        const int bottom = p[stride] * (256 - ax) + p[stride + 1] * ax;
        out[u] = static_cast<std::uint8_t>((top * (256 - ay) + bottom * ay + (1 << 15)) >> 16);
      }
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + dst_[0][static_cast<std::size_t>(phase_++ % (w_ * h_))] + dst_[1][7];
  return {static_cast<double>(t1 - t0), 2.0 * w_ * h_};
}

KernelRep FrontendKernels::Pyramid(NowFn now) {
  // image_ops.cpp ImagePyramid::Build.
  double units = 0;
  const std::int64_t t0 = now();
  std::uint8_t* base = pyr_[phase_ & 1].data();
  for (int l = 1; l < levels_; ++l) {
    const int sw = w_ >> (l - 1), dw = w_ >> l, dh = h_ >> l;
    const std::uint8_t* s = base + level_offset_[static_cast<std::size_t>(l) - 1];
    std::uint8_t* d = base + level_offset_[static_cast<std::size_t>(l)];
    for (int y = 0; y < dh; ++y) {
      const std::uint8_t* a = s + static_cast<std::ptrdiff_t>(2 * y) * sw;
      const std::uint8_t* b = a + sw;
      std::uint8_t* o = d + static_cast<std::ptrdiff_t>(y) * dw;
      for (int x = 0; x < dw; ++x) {
        const int sum = a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1];
        o[x] = static_cast<std::uint8_t>((sum + 2) >> 2);
      }
    }
    units += static_cast<double>(dw) * dh;
  }
  const std::int64_t t1 = now();
  ++phase_;
  g_kernel_sink = g_kernel_sink + base[level_offset_[1] + 5];
  return {static_cast<double>(t1 - t0), units};
}

KernelRep FrontendKernels::Fast(NowFn now, int rows) {
  // image_ops.cpp BestCornerInRect (mask test, best-score update) over FastFull.
  const std::uint8_t* img = pyr_[0].data();
  const int y_begin = 3 + (phase_++ * 37) % std::max(1, h_ - 6 - rows);
  const int y_end = std::min(h_ - 3, y_begin + rows);
  const std::int64_t t0 = now();
  float best = 0.0f;
  int bx = -1, by = -1;
  for (int y = y_begin; y < y_end; ++y) {
    const std::uint8_t* m = mask_.data() + static_cast<std::ptrdiff_t>(y) * w_;
    for (int x = 0; x < w_; ++x) {
      if (!m[x]) continue;
      const float s = static_cast<float>(FastFull(img + static_cast<std::ptrdiff_t>(y) * w_ + x, w_, 12));
      if (s > best) {
        best = s;
        bx = x;
        by = y;
      }
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + best + bx + by;
  return {static_cast<double>(t1 - t0), static_cast<double>(y_end - y_begin) * w_};
}

KernelRep FrontendKernels::Lk(NowFn now, int calls) {
  const std::uint8_t* from[8];
  const std::uint8_t* to[8];
  int widths[8], heights[8];
  for (int l = 0; l < levels_; ++l) {
    from[l] = pyr_[0].data() + level_offset_[static_cast<std::size_t>(l)];
    to[l] = pyr_[1].data() + level_offset_[static_cast<std::size_t>(l)];
    widths[l] = w_ >> l;
    heights[l] = h_ >> l;
  }
  const int margin = 4 * (1 << levels_) + 8;
  float acc = 0.0f;
  const std::int64_t t0 = now();
  for (int k = 0; k < calls; ++k) {
    const int i = k + phase_ * 131;
    const float x = static_cast<float>(margin + (i * 53) % (w_ - 2 * margin)) + 0.3f;
    const float y = static_cast<float>(margin + (i * 29) % (h_ - 2 * margin)) + 0.6f;
    acc += lk_patch_ == 9 ? LkCall<9>(from, to, widths, heights, levels_, lk_iterations_, x, y, x + 3.0f, y - 2.0f)
                          : LkCall<7>(from, to, widths, heights, levels_, lk_iterations_, x, y, x + 3.0f, y - 2.0f);
  }
  const std::int64_t t1 = now();
  ++phase_;
  g_kernel_sink = g_kernel_sink + acc;
  return {static_cast<double>(t1 - t0), static_cast<double>(calls)};
}

KernelRep FrontendKernels::Shift(NowFn now) {
  // image_ops.cpp EstimateGlobalShift on the top level: the bias pass and the (2r+1)^2
  // SAD sums; units are the SAD samples (the bias pass and the argmin are counted in them).
  const int l = levels_ - 1, w = w_ >> l, h = h_ >> l, r = shift_r_, stride = shift_stride_;
  const std::uint8_t* a = pyr_[0].data() + level_offset_[static_cast<std::size_t>(l)];
  const std::uint8_t* b = pyr_[1].data() + level_offset_[static_cast<std::size_t>(l)];
  const std::int64_t t0 = now();
  std::int64_t sum_a = 0, sum_b = 0, count = 0;
  for (int y = 0; y < h; y += stride) {
    for (int x = 0; x < w; x += stride) {
      sum_a += a[y * w + x];
      sum_b += b[y * w + x];
      ++count;
    }
  }
  const int bias = static_cast<int>(std::lround(static_cast<double>(sum_b - sum_a) / static_cast<double>(count)));
  double units = 0, best = 1e30, total = 0;
  for (int sy = -r; sy <= r; ++sy) {
    for (int sx = -r; sx <= r; ++sx) {
      std::int64_t sad = 0, n = 0;
      for (int y = r; y < h - r; y += stride) {
        const std::uint8_t* pa = a + static_cast<std::ptrdiff_t>(y) * w;
        const std::uint8_t* pb = b + static_cast<std::ptrdiff_t>(y + sy) * w + sx;
        for (int x = r; x < w - r; x += stride) {
          const int e = static_cast<int>(pb[x]) - static_cast<int>(pa[x]) - bias;
          sad += e < 0 ? -e : e;
          ++n;
        }
      }
      const double c = static_cast<double>(sad) / static_cast<double>(n);
      total += c;
      best = std::min(best, c);
      units += static_cast<double>(n);
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + best + total;
  return {static_cast<double>(t1 - t0), units};
}

KernelRep FrontendKernels::Zncc(NowFn now, int features) {
  // stereo_matcher.cpp LoadPatch, Zncc and Scan (one direction of MatchAlongRow, full range).
  constexpr int kW = 7, kN = 49;
  const std::uint8_t* left = pyr_[0].data();
  const std::uint8_t* right = pyr_[1].data();
  double acc = 0;
  double probes = 0;
  const std::int64_t t0 = now();
  for (int f = 0; f < features; ++f) {
    const int i = f + phase_ * 97;
    const int y = 8 + (i * 37) % (h_ - 16), x = max_d_ + 8 + (i * 53) % (w_ - max_d_ - 16);
    int pv[kN];
    std::int64_t psum = 0, psq = 0;
    for (int r = 0; r < kW; ++r) {
      const std::uint8_t* row = left + static_cast<std::ptrdiff_t>(y - 3 + r) * w_ + x - 3;
      for (int c = 0; c < kW; ++c) {
        const int v = row[c];
        pv[r * kW + c] = v;
        psum += v;
        psq += v * v;
      }
    }
    const double n = kN;
    const double var_p = n * static_cast<double>(psq) - static_cast<double>(psum * psum);
    for (int d = 1; d <= max_d_; ++d) {
      int sum = 0, sum_sq = 0, cross = 0;
      for (int r = 0; r < kW; ++r) {
        const std::uint8_t* row = right + static_cast<std::ptrdiff_t>(y - 3 + r) * w_ + x - d - 3;
        const int* p = pv + r * kW;
        for (int c = 0; c < kW; ++c) {
          const int v = row[c];
          sum += v;
          sum_sq += v * v;
          cross += v * p[c];
        }
      }
      const double var_r = n * sum_sq - static_cast<double>(sum) * sum;
      float z = -1.0f;
      if (var_r > 0.0 && var_p > 0.0) {
        const double cov = n * cross - static_cast<double>(psum) * sum;
        z = static_cast<float>(cov / std::sqrt(var_p * var_r));
      }
      scores_[static_cast<std::size_t>(d)] = z;
    }
    float best = -2.0f, second = -2.0f;
    int best_d = -1;
    for (int d = 1; d <= max_d_; ++d) {
      if (scores_[static_cast<std::size_t>(d)] > best) {
        best = scores_[static_cast<std::size_t>(d)];
        best_d = d;
      }
    }
    for (int d = 1; d <= max_d_; ++d) {
      if (d >= best_d - 1 && d <= best_d + 1) continue;
      if (scores_[static_cast<std::size_t>(d)] > second) second = scores_[static_cast<std::size_t>(d)];
    }
    acc += best + second + best_d;
    probes += max_d_;
  }
  const std::int64_t t1 = now();
  ++phase_;
  g_kernel_sink = g_kernel_sink + acc;
  return {static_cast<double>(t1 - t0), probes};
}

KernelRep CholeskyRef(NowFn now) {
  constexpr int kN = 54;
  static Eigen::MatrixXd spd;
  if (spd.rows() != kN) {
    std::mt19937_64 rng(7);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::MatrixXd A(kN + 10, kN);
    for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
    spd = A.transpose() * A + Eigen::MatrixXd::Identity(kN, kN);
  }
  static Eigen::MatrixXd S(kN, kN);
  constexpr int kInner = 20;
  double ns = 0;
  for (int k = 0; k < kInner; ++k) {
    S = spd;
    const std::int64_t t0 = now();
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(S);
    ns += static_cast<double>(now() - t0);
    g_kernel_sink = g_kernel_sink + S(kN - 1, kN - 1) + (llt.info() == Eigen::Success ? 1.0 : 0.0);
  }
  return {ns, kInner * static_cast<double>(kN) * kN * kN / 3.0};
}

KernelRep CorrelationRef(NowFn now, int features) {
  constexpr int kW = 752, kH = 480, kRange = 96;
  static std::vector<std::uint8_t> img;
  static int pv[49];
  if (img.empty()) {
    Noise(&img, static_cast<std::size_t>(kW * kH), 11);
    for (int i = 0; i < 49; ++i) pv[i] = img[static_cast<std::size_t>(i * 131)];
  }
  const std::int64_t t0 = now();
  long acc = 0;
  for (int f = 0; f < features; ++f) {
    const int y = 8 + (f * 37) % (kH - 16), x0 = 110 + (f * 53) % (kW - 230);
    for (int d = 0; d < kRange; ++d) {
      int sum = 0, sum_sq = 0, cross = 0;
      for (int rr = 0; rr < 7; ++rr) {
        const std::uint8_t* row = img.data() + static_cast<std::ptrdiff_t>((y - 3 + rr) * kW + x0 - d - 3);
        const int* p = pv + rr * 7;
        for (int c = 0; c < 7; ++c) {
          const int v = row[c];
          sum += v;
          sum_sq += v * v;
          cross += v * p[c];
        }
      }
      acc += sum + sum_sq + cross;
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + static_cast<double>(acc);
  return {static_cast<double>(t1 - t0), static_cast<double>(features) * kRange * 49 * 5};
}

KernelRep CopyRef(NowFn now, std::vector<std::uint8_t>* a, std::vector<std::uint8_t>* b) {
  constexpr int kW = 752, kH = 480;
  const std::size_t n = static_cast<std::size_t>(kW) * kH;
  if (a->size() != 2 * n) Noise(a, 2 * n, 3);
  if (b->size() != 2 * n) b->assign(2 * n, 0);
  const std::int64_t t0 = now();
  for (int k = 0; k < 2; ++k) {
    for (int y = 0; y < kH; ++y) {
      std::memcpy(b->data() + k * n + static_cast<std::size_t>(y) * kW,
                  a->data() + k * n + static_cast<std::size_t>(y) * kW, kW);
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + (*b)[n + 17];
  return {static_cast<double>(t1 - t0), 2.0 * 2.0 * static_cast<double>(n)};
}

}  // namespace swba::timing
