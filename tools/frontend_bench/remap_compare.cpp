#include "remap_compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <ctime>

namespace swba::bench {

namespace {

std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Both references from the exact point map, with the inside test of the previous table.
struct References {
  int width = 0, height = 0, src_width = 0;
  std::vector<double> xs, ys;        // raw coordinates, NaN without a source
  std::vector<std::int32_t> tap;        // y0 * src_width + x0, or -1
  std::vector<std::int32_t> dense_tap;  // the same, 0 without a source (previous table)
  std::vector<std::uint16_t> frac;      // (ax << 8) | ay
  std::vector<std::uint8_t> valid;      // 1: a source

  void Build(const StereoPinhole& rect, const Mat3& R, const PinholeCamera& raw) {
    width = rect.width;
    height = rect.height;
    src_width = raw.width;
    const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    xs.assign(n, std::nan(""));
    ys.assign(n, std::nan(""));
    tap.assign(n, -1);
    dense_tap.assign(n, 0);
    frac.assign(n, 0);
    valid.assign(n, 0);
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * width + u);
        double x = 0.0, y = 0.0;
        if (!frontend::RectifiedToRaw(rect, R, raw, u, v, &x, &y)) continue;
        if (!(x >= 0.0 && y >= 0.0 && x < raw.width - 1 && y < raw.height - 1)) continue;
        xs[i] = x;
        ys[i] = y;
        const double fx = std::floor(x), fy = std::floor(y);
        int ax = static_cast<int>(std::lround((x - fx) * 256.0));
        int ay = static_cast<int>(std::lround((y - fy) * 256.0));
        int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
        if (ax == 256) { ax = 0; ++x0; }
        if (ay == 256) { ay = 0; ++y0; }
        if (x0 > raw.width - 2) { x0 = raw.width - 2; ax = 255; }
        if (y0 > raw.height - 2) { y0 = raw.height - 2; ay = 255; }
        tap[i] = y0 * raw.width + x0;
        dense_tap[i] = tap[i];
        frac[i] = static_cast<std::uint16_t>((ax << 8) | ay);
        valid[i] = 1;
      }
    }
  }

  // The previous product remap, verbatim in its arithmetic and passes: the dense
  // per-pixel table (4-byte tap, 2 fraction bytes, a validity byte), per chunk of 256
  // pixels a scalar gather of the two tap words (strided sources: the tap's row by a
  // division) and the 16-bit blend; its output equals the formula at the exact point.
  void ApplyDense(const ImageView& src, const MutableImageView& dst) const {
    constexpr int kChunk = 256;
    std::uint16_t top[kChunk], bottom[kChunk];
    const std::ptrdiff_t pad = src.stride - src_width;
    for (int v = 0; v < height; ++v) {
      std::uint8_t* out = dst.Row(v);
      const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
      for (int u0 = 0; u0 < width; u0 += kChunk) {
        const int n = std::min(kChunk, width - u0);
        const std::size_t i0 = row + static_cast<std::size_t>(u0);
        const std::int32_t* t = dense_tap.data() + i0;
        for (int i = 0; i < n; ++i) {
          const std::ptrdiff_t y0 = pad == 0 ? 0 : t[i] / src_width;
          const std::uint8_t* p = src.data + (t[i] + y0 * pad);
          top[i] = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
          bottom[i] = static_cast<std::uint16_t>(p[src.stride] | (p[src.stride + 1] << 8));
        }
        const std::uint16_t* fr = frac.data() + i0;
        const std::uint8_t* va = valid.data() + i0;
        for (int i = 0; i < n; ++i) {
          const auto ax = static_cast<std::uint16_t>(fr[i] >> 8);
          const auto ay = static_cast<std::uint16_t>(fr[i] & 0xff);
          const auto ry = static_cast<std::uint16_t>(256 - ay);
          const auto p00 = static_cast<std::uint16_t>(top[i] & 0xff), p01 = static_cast<std::uint16_t>(top[i] >> 8);
          const auto p10 = static_cast<std::uint16_t>(bottom[i] & 0xff),
                     p11 = static_cast<std::uint16_t>(bottom[i] >> 8);
          const auto tp = static_cast<std::uint16_t>(p00 * 256 + ax * (p01 - p00));
          const auto bt = static_cast<std::uint16_t>(p10 * 256 + ax * (p11 - p10));
          const auto A = static_cast<std::uint16_t>((tp >> 8) * ry + (bt >> 8) * ay);
          const auto B = static_cast<std::uint16_t>((tp & 0xff) * ry + (bt & 0xff) * ay);
          const auto value = static_cast<std::uint16_t>((A + (B >> 8) + 128) >> 8);
          out[u0 + i] = static_cast<std::uint8_t>(value * va[i]);
        }
      }
    }
  }

  // Bilinear in double at the exact raw coordinate, unrounded.
  double FloatAt(const ImageView& src, std::size_t i) const {
    const double x = xs[i], y = ys[i];
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double ax = x - x0, ay = y - y0;
    const std::uint8_t* p = src.Row(y0) + x0;
    const double top = p[0] * (1.0 - ax) + p[1] * ax;
    const double bottom = p[src.stride] * (1.0 - ax) + p[src.stride + 1] * ax;
    return top * (1.0 - ay) + bottom * ay;
  }
};

struct Sums {
  double abs_table = 0.0, abs_scalar = 0.0, max_table = 0.0, max_scalar = 0.0;
  std::size_t pixels = 0, differ = 0;
  int max_differ = 0;
  std::int64_t table_ns = 0, scalar_ns = 0, timed_px = 0;
};

void CompareOne(const frontend::RemapTable& table, const References& ref, const ImageView& src,
                int passes, std::vector<std::uint8_t>* a, std::vector<std::uint8_t>* b, Sums* s) {
  const MutableImageView da{a->data(), ref.width, ref.height, ref.width};
  const MutableImageView db{b->data(), ref.width, ref.height, ref.width};
  std::int64_t best_table = INT64_MAX, best_scalar = INT64_MAX;
  for (int pass = 0; pass < passes; ++pass) {
    const std::int64_t t0 = ThreadCpuNs();
    table.Apply(src, da);
    const std::int64_t t1 = ThreadCpuNs();
    ref.ApplyDense(src, db);
    const std::int64_t t2 = ThreadCpuNs();
    best_table = std::min(best_table, t1 - t0);
    best_scalar = std::min(best_scalar, t2 - t1);
  }
  s->table_ns += best_table;
  s->scalar_ns += best_scalar;
  s->timed_px += static_cast<std::int64_t>(ref.width) * ref.height;
  for (std::size_t i = 0; i < a->size(); ++i) {
    if ((*a)[i] != (*b)[i]) ++s->differ;
    s->max_differ = std::max(s->max_differ, std::abs((*a)[i] - (*b)[i]));
    if (!std::isfinite(ref.xs[i])) continue;
    const double f = ref.FloatAt(src, i);
    const double et = std::fabs((*a)[i] - f), es = std::fabs((*b)[i] - f);
    s->abs_table += et;
    s->abs_scalar += es;
    s->max_table = std::max(s->max_table, et);
    s->max_scalar = std::max(s->max_scalar, es);
    ++s->pixels;
  }
}

}  // namespace

bool CompareRemaps(const frontend::StereoRectification& rect, const StereoCalibration& calib,
                   const std::vector<test::StereoPairImages>& pairs, int passes,
                   RemapCompareResult* out, std::string* error) {
  frontend::RemapTable table[2];
  References ref[2];
  const Mat3* R[2] = {&rect.R_rect_left, &rect.R_rect_right};
  const PinholeCamera* raw[2] = {&calib.left, &calib.right};
  for (int c = 0; c < 2; ++c) {
    const Status st = table[c].Init(rect.model, *R[c], *raw[c]);
    if (!st.ok()) {
      *error = st.ToText().c_str;
      return false;
    }
    ref[c].Build(rect.model, *R[c], *raw[c]);
  }
  const std::size_t n = static_cast<std::size_t>(rect.model.width) *
                        static_cast<std::size_t>(rect.model.height);
  std::vector<std::uint8_t> a(n), b(n);
  Sums s;
  for (const test::StereoPairImages& p : pairs) {
    CompareOne(table[0], ref[0], p.left.View(), passes, &a, &b, &s);
    CompareOne(table[1], ref[1], p.right.View(), passes, &a, &b, &s);
  }
  out->pixels = s.pixels;
  out->differ_from_scalar = s.differ;
  out->max_from_scalar = s.max_differ;
  const double np = s.pixels > 0 ? static_cast<double>(s.pixels) : 1.0;
  out->mean_abs_table = s.abs_table / np;
  out->mean_abs_scalar = s.abs_scalar / np;
  out->max_abs_table = s.max_table;
  out->max_abs_scalar = s.max_scalar;
  const double tp = s.timed_px > 0 ? static_cast<double>(s.timed_px) : 1.0;
  out->table_ns_per_px = static_cast<double>(s.table_ns) / tp;
  out->scalar_ns_per_px = static_cast<double>(s.scalar_ns) / tp;
  return true;
}

void PrintRemapComparison(const char* name, const RemapCompareResult& r) {
  std::printf("--- remap, %s: %zu valid pixels\n", name, r.pixels);
  std::printf("  vs floating-point bilinear [grey]: compact map max %.3f mean %.4f; previous dense table "
              "max %.3f mean %.4f; outputs differing from the dense table: %zu px (max %d grey)\n",
              r.max_abs_table, r.mean_abs_table, r.max_abs_scalar, r.mean_abs_scalar,
              r.differ_from_scalar, r.max_from_scalar);
  std::printf("  speed (thread CPU time, per image the fastest pass, same run): compact map %.3f ns/px, "
              "previous dense table %.3f ns/px, ratio compact / dense %.3f (speed-up %.2fx)\n",
              r.table_ns_per_px, r.scalar_ns_per_px, r.table_ns_per_px / r.scalar_ns_per_px,
              r.scalar_ns_per_px / r.table_ns_per_px);
}

}  // namespace swba::bench
