// Calibration kernels (kernels.hpp): the front-end's own inner functions on inputs that force
// their longest path, plus the reference kernels of the target files' rates.
#include "kernels.hpp"

#include "estimator/core/capacities.hpp"
#include "estimator/frontend/brief.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "estimator/frontend/lk_tracker.hpp"
#include "estimator/frontend/rectifier.hpp"
#include "estimator/frontend/stereo_matcher.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

namespace swba::timing {

volatile double g_kernel_sink = 0.0;

namespace {

// Evicts a buffer from every cache level (outside the timed region): each repetition starts
// with its inputs in memory, as a frame does on the board after the estimator ran over its
// arena (megabytes: more than an A72's 1 MB L2). Without a user-level flush instruction the
// repetition runs warm (a lower cost, said in docs/timing_budget.md).
void Evict(const void* p, std::size_t bytes) {
  const char* c = static_cast<const char*>(p);
#if defined(__x86_64__) || defined(__i386__)
  for (std::size_t i = 0; i < bytes; i += 64) __builtin_ia32_clflush(c + i);
  __builtin_ia32_mfence();
#elif defined(__aarch64__)
  for (std::size_t i = 0; i < bytes; i += 64) asm volatile("dc civac, %0" ::"r"(c + i) : "memory");
  asm volatile("dsb ish" ::: "memory");
#else
  (void)c;
  (void)bytes;
#endif
}
template <typename T>
void Evict(const std::vector<T>& v) {
  Evict(v.data(), v.size() * sizeof(T));
}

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

}  // namespace

struct FrontendKernels::Impl {
  int w = 0, h = 0, levels = 0;
  frontend::FrontendConfig cfg;
  frontend::RemapTable remap_left, remap_right;
  std::vector<std::uint8_t> tex;  // (w + 64) x (h + 8)
  int tex_stride = 0;
  std::vector<std::uint8_t> rect_left, rect_right;
  frontend::ImagePyramid from, to, scratch;
  std::vector<std::uint8_t> right;  // the right image for the matcher: left shifted by 24 px
  std::vector<std::uint8_t> mask;
  std::size_t pyramid_bytes = 0;
  int phase = 0;
  ImageView Crop(int x0, int y0) const {
    return ImageView{tex.data() + static_cast<std::ptrdiff_t>(y0 * tex_stride + x0), w, h, tex_stride};
  }
};

FrontendKernels::FrontendKernels() : impl_(new Impl) {}
FrontendKernels::~FrontendKernels() = default;

namespace {
void CopyInto(const ImageView& src, const MutableImageView& dst) {
  for (int y = 0; y < dst.height; ++y) std::memcpy(dst.Row(y), src.Row(y), static_cast<std::size_t>(dst.width));
}
}  // namespace

Status FrontendKernels::Init(const StereoCalibration& raw, const frontend::FrontendConfig& cfg, int width,
                             int height) {
  Impl& m = *impl_;
  m.w = width;
  m.h = height;
  m.levels = cfg.pyramid_levels;
  m.cfg = cfg;
  m.cfg.lk.epsilon_px = 0.0f;  // every level to the iteration cap
  frontend::StereoRectification rect;
  SWBA_RETURN_IF_ERROR(frontend::ComputeStereoRectification(raw, &rect));
  SWBA_RETURN_IF_ERROR(m.remap_left.Init(rect.model, rect.R_rect_left, raw.left));
  SWBA_RETURN_IF_ERROR(m.remap_right.Init(rect.model, rect.R_rect_right, raw.right));
  m.tex_stride = width + 64;
  Texture(&m.tex, m.tex_stride, height + 8, 77);
  m.rect_left.assign(static_cast<std::size_t>(width * height), 0);
  m.rect_right.assign(static_cast<std::size_t>(width * height), 0);
  SWBA_RETURN_IF_ERROR(m.from.Init(width, height, m.levels));
  SWBA_RETURN_IF_ERROR(m.to.Init(width, height, m.levels));
  SWBA_RETURN_IF_ERROR(m.scratch.Init(width, height, m.levels));
  CopyInto(m.Crop(16, 2), m.from.Level(0));
  CopyInto(m.Crop(19, 4), m.to.Level(0));  // the LK target: moved by (3, 2) px
  CopyInto(m.Crop(16, 2), m.scratch.Level(0));
  m.from.Build();
  m.to.Build();
  m.right.assign(static_cast<std::size_t>(width * height), 0);
  const MutableImageView rv{m.right.data(), width, height, width};
  CopyInto(m.Crop(16 + 24, 2), rv);
  m.mask.assign(static_cast<std::size_t>(width * height), 0);
  for (int y = 3; y < height - 3; ++y) {
    for (int x = 3; x < width - 3; ++x) m.mask[static_cast<std::size_t>(y * width + x)] = 1;
  }
  for (int l = 0; l < m.levels; ++l) m.pyramid_bytes += static_cast<std::size_t>((width >> l) * (height >> l));
  return Status::Ok();
}

KernelRep FrontendKernels::Remap(NowFn now) {
  Impl& m = *impl_;
  const ImageView left = m.Crop(8 + (m.phase & 7), 1), right = m.Crop(40 - (m.phase & 7), 3);
  ++m.phase;
  const MutableImageView dl{m.rect_left.data(), m.w, m.h, m.w}, dr{m.rect_right.data(), m.w, m.h, m.w};
  Evict(m.tex);
  Evict(m.rect_left);
  Evict(m.rect_right);
  const std::int64_t t0 = now();
  m.remap_left.Apply(left, dl);
  m.remap_right.Apply(right, dr);
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + m.rect_left[static_cast<std::size_t>(m.w * m.h / 2)];
  return {static_cast<double>(t1 - t0), 2.0 * m.w * m.h};
}

KernelRep FrontendKernels::Pyramid(NowFn now) {
  Impl& m = *impl_;
  Evict(m.scratch.Level(0).data, m.pyramid_bytes);
  const std::int64_t t0 = now();
  m.scratch.Build();
  const std::int64_t t1 = now();
  double units = 0;
  for (int l = 1; l < m.levels; ++l) units += static_cast<double>((m.w >> l) * (m.h >> l));
  g_kernel_sink = g_kernel_sink + m.scratch.Level(m.levels - 1).Row(3)[3];
  return {static_cast<double>(t1 - t0), units};
}

KernelRep FrontendKernels::Fast(NowFn now) {
  // DetectNew's search with every cell empty: BestCornerInRect per 32x32 cell.
  Impl& m = *impl_;
  const ImageView img = m.from.Level(0).View();
  const int cell = m.cfg.grid_cell_px;
  Evict(img.data, static_cast<std::size_t>(m.w * m.h));
  Evict(m.mask);
  float acc = 0.0f;
  const std::int64_t t0 = now();
  for (int y0 = 0; y0 < m.h; y0 += cell) {
    for (int x0 = 0; x0 < m.w; x0 += cell) {
      int bx = -1, by = -1;
      acc += frontend::BestCornerInRect(img, m.mask.data(), x0, y0, std::min(x0 + cell, m.w), std::min(y0 + cell, m.h),
                                        0, m.cfg.fast_threshold, m.cfg.shi_tomasi_min, &bx, &by);
    }
  }
  const std::int64_t t1 = now();
  g_kernel_sink = g_kernel_sink + static_cast<double>(acc);
  return {static_cast<double>(t1 - t0), static_cast<double>(m.w) * m.h};
}

KernelRep FrontendKernels::Brief(NowFn now) {
  // Relocalise's descriptor work at its most: every train and query descriptor computed
  // (frontend_relocalise.cpp), then the query x train Hamming matching (brief.cpp).
  Impl& m = *impl_;
  const ImageView l1 = m.from.Level(1).View();
  constexpr int kTrain = static_cast<int>(kMaxFeatures), kQuery = frontend::kMaxRelocQuery;
  static frontend::Descriptor train[kTrain], query[kQuery];
  static int match[kQuery];
  Evict(l1.data, static_cast<std::size_t>(l1.width * l1.height));
  const int margin = 2 * frontend::kBriefBorder;
  const std::int64_t t0 = now();
  int n = 0;
  for (int i = 0; i < kTrain + kQuery; ++i) {
    const int j = i + m.phase * 61;
    const float u = static_cast<float>(margin + (j * 53) % (m.w - 2 * margin));
    const float v = static_cast<float>(margin + (j * 29) % (m.h - 2 * margin));
    n += frontend::ComputeBrief(l1, u, v, i < kTrain ? &train[i] : &query[i - kTrain]) ? 1 : 0;
  }
  const frontend::DescriptorMatchParams mp;
  const int matched = frontend::MatchDescriptors(query, kQuery, train, kTrain, mp, match);
  const std::int64_t t1 = now();
  ++m.phase;
  g_kernel_sink = g_kernel_sink + n + matched;
  return {static_cast<double>(t1 - t0), 1.0};
}

KernelRep FrontendKernels::Lk(NowFn now, int calls) {
  Impl& m = *impl_;
  Evict(m.from.Level(0).data, m.pyramid_bytes);
  Evict(m.to.Level(0).data, m.pyramid_bytes);
  const int margin = 16 * (1 << (m.levels - 1));  // every level's patch inside the image
  float acc = 0.0f;
  int done = 0;
  const std::int64_t t0 = now();
  for (int k = 0; k < calls; ++k) {
    const int i = k + m.phase * 131;
    const float x = static_cast<float>(margin + (i * 53) % (m.w - 2 * margin)) + 0.3f;
    const float y = static_cast<float>(margin + (i * 29) % (m.h - 2 * margin)) + 0.6f;
    float u = 0.0f, v = 0.0f;
    // With a predicted scale (the template resampled with a weight set per tap: the dearer
    // of LK's two paths; re-predicted and relocalised guesses take it).
    const frontend::LkOutcome r =
        frontend::TrackPointScaled(m.from, m.to, x, y, x + 1.0f, y + 1.0f, 1.1f, m.cfg.lk, &u, &v);
    done += r == frontend::LkOutcome::kOk || r == frontend::LkOutcome::kDiverged ? 1 : 0;
    acc += u + v;
  }
  const std::int64_t t1 = now();
  ++m.phase;
  g_kernel_sink = g_kernel_sink + static_cast<double>(acc);
  // Only the calls that ran every level count (an early failure would be a cheaper unit).
  return {static_cast<double>(t1 - t0), static_cast<double>(done)};
}

KernelRep FrontendKernels::Shift(NowFn now) {
  Impl& m = *impl_;
  const int top = m.levels - 1, scale = 1 << top;
  const ImageView a = m.from.Level(top).View(), b = m.to.Level(top).View();
  const int r = std::clamp(std::min((m.cfg.rescue_max_shift_px + scale - 1) / scale, (std::min(a.width, a.height) - 8) / 4),
                           1, frontend::kMaxGlobalShift);
  const int stride = std::max(1, static_cast<int>(std::sqrt(static_cast<double>(a.width * a.height) / 3000.0)));
  Evict(a.data, static_cast<std::size_t>(a.width * a.height));
  Evict(b.data, static_cast<std::size_t>(b.width * b.height));
  float dx = 0.0f, dy = 0.0f;
  const std::int64_t t0 = now();
  const bool ok = frontend::EstimateGlobalShift(a, b, r, stride, &dx, &dy);
  const std::int64_t t1 = now();
  double n = 0;
  for (int y = r; y < a.height - r; y += stride) {
    for (int x = r; x < a.width - r; x += stride) n += 1;
  }
  g_kernel_sink = g_kernel_sink + static_cast<double>(dx + dy) + (ok ? 1 : 0);
  return {static_cast<double>(t1 - t0), n * (2 * r + 1) * (2 * r + 1)};
}

KernelRep FrontendKernels::Match(NowFn now, int calls) {
  Impl& m = *impl_;
  const ImageView left = m.from.Level(0).View();
  const ImageView right{m.right.data(), m.w, m.h, m.w};
  const int d_max = m.cfg.stereo.max_disparity_px;
  Evict(left.data, static_cast<std::size_t>(m.w * m.h));
  Evict(m.right);
  float acc = 0.0f;
  const std::int64_t t0 = now();
  for (int k = 0; k < calls; ++k) {
    const int i = k + m.phase * 97;
    const int y = 8 + (i * 37) % (m.h - 16), x = d_max + 8 + (i * 53) % (m.w - d_max - 16);
    float d = 0.0f;
    (void)frontend::MatchAlongRow(left, right, x, y, 1, d_max, m.cfg.stereo, &d);
    acc += d;
  }
  const std::int64_t t1 = now();
  ++m.phase;
  g_kernel_sink = g_kernel_sink + static_cast<double>(acc);
  return {static_cast<double>(t1 - t0), static_cast<double>(calls)};
}

KernelRep CholeskyRef(NowFn now, int inner) {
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
  const int kInner = inner;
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
  for (std::size_t k = 0; k < 2; ++k) {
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
