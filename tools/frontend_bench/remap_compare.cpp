#include "remap_compare.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <ctime>

namespace swba::bench {

namespace {

std::int64_t ThreadCpuNs() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

// Both references from the same point map and the same inside test as RemapTable::Init.
struct References {
  int width = 0, height = 0, src_width = 0;
  std::vector<double> xs, ys;        // raw coordinates, NaN without a source
  std::vector<std::int32_t> tap;     // previous layout: y0 * src_width + x0, or -1
  std::vector<std::uint16_t> frac;   // (ax << 8) | ay

  void Build(const StereoPinhole& rect, const Mat3& R, const PinholeCamera& raw) {
    width = rect.width;
    height = rect.height;
    src_width = raw.width;
    const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    xs.assign(n, std::nan(""));
    ys.assign(n, std::nan(""));
    tap.assign(n, -1);
    frac.assign(n, 0);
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
        frac[i] = static_cast<std::uint16_t>((ax << 8) | ay);
      }
    }
  }

  // The previous product remap, verbatim in its arithmetic and control flow.
  void ApplyScalar(const ImageView& src, const MutableImageView& dst) const {
    const bool dense = src.stride == src_width;
    for (int v = 0; v < height; ++v) {
      std::uint8_t* out = dst.Row(v);
      const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width);
      const std::int32_t* tr = tap.data() + row;
      const std::uint16_t* fr = frac.data() + row;
      for (int u = 0; u < width; ++u) {
        const std::int32_t t = tr[u];
        if (t < 0) {
          out[u] = 0;
          continue;
        }
        const std::uint8_t* p = dense ? src.data + t : src.Row(t / src_width) + t % src_width;
        const int ax = fr[u] >> 8, ay = fr[u] & 0xff;
        const int top = p[0] * (256 - ax) + p[1] * ax;
        const int bottom = p[src.stride] * (256 - ax) + p[src.stride + 1] * ax;
        out[u] = static_cast<std::uint8_t>((top * (256 - ay) + bottom * ay + (1 << 15)) >> 16);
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
    ref.ApplyScalar(src, db);
    const std::int64_t t2 = ThreadCpuNs();
    best_table = std::min(best_table, t1 - t0);
    best_scalar = std::min(best_scalar, t2 - t1);
  }
  s->table_ns += best_table;
  s->scalar_ns += best_scalar;
  s->timed_px += static_cast<std::int64_t>(ref.width) * ref.height;
  for (std::size_t i = 0; i < a->size(); ++i) {
    if ((*a)[i] != (*b)[i]) ++s->differ;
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
  std::printf("  vs floating-point bilinear [grey]: table max %.3f mean %.4f; previous scalar "
              "max %.3f mean %.4f; outputs differing from the previous scalar: %zu px\n",
              r.max_abs_table, r.mean_abs_table, r.max_abs_scalar, r.mean_abs_scalar,
              r.differ_from_scalar);
  std::printf("  speed (thread CPU time, per image the fastest pass, same run): table %.3f ns/px, "
              "previous scalar %.3f ns/px, ratio table / scalar %.3f (speed-up %.2fx)\n",
              r.table_ns_per_px, r.scalar_ns_per_px, r.table_ns_per_px / r.scalar_ns_per_px,
              r.scalar_ns_per_px / r.table_ns_per_px);
}

}  // namespace swba::bench
