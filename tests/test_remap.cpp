// RemapTable (estimator/frontend/rectifier.hpp): the compact map's raw points against the
// exact point map (EuRoC and a 100-degree fisheye), the remap against the fixed-point
// formula evaluated pixel by pixel at those points, against the remap at the exact points
// and a floating-point bilinear remap, the border policy, strided sources, and no
// allocation after Init.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "estimator/frontend/rectifier.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

constexpr int kW = 752, kH = 480;

// The fixed-point bilinear formula of the header, in plain 32-bit integers, at a raw point
// in 1/256 px (both taps inside).
int FormulaPixel(const ImageView& src, int x256, int y256) {
  const int x0 = x256 >> 8, y0 = y256 >> 8, ax = x256 & 255, ay = y256 & 255;
  const std::uint8_t* p = src.Row(y0) + x0;
  const int top = p[0] * (256 - ax) + p[1] * ax;
  const int bottom = p[src.stride] * (256 - ax) + p[src.stride + 1] * ax;
  return (top * (256 - ay) + bottom * ay + (1 << 15)) >> 16;
}

// The remap at the exact point (RectifiedToRaw, rounded to 1/256 px; what a dense
// per-pixel table holds), with the same inside rule. -1: no source.
int ExactPixel(const StereoPinhole& rect, const Mat3& R, const PinholeCamera& raw,
               const ImageView& src, int u, int v) {
  double xs = 0.0, ys = 0.0;
  if (!RectifiedToRaw(rect, R, raw, u, v, &xs, &ys)) return -1;
  const long x = std::lround(xs * 256.0), y = std::lround(ys * 256.0);
  if (x < 0 || y < 0 || x >= (raw.width - 1) * 256L || y >= (raw.height - 1) * 256L) return -1;
  return FormulaPixel(src, static_cast<int>(x), static_cast<int>(y));
}

// A 100-degree-class fisheye pair (equidistant, 848 x 800, f 286 px: 142 degrees across).
StereoCalibration FisheyeCalibration() {
  StereoCalibration c;
  c.rectified = false;
  c.left = PinholeCamera{285.72, 285.93, 421.31, 398.14, -0.0048, 0.0408, 0.0, 0.0, 848, 800};
  c.left.model = DistortionModel::kEquidistant;
  c.left.k3 = -0.0385;
  c.left.k4 = 0.0065;
  c.right = PinholeCamera{286.11, 286.27, 426.24, 401.73, -0.0052, 0.0415, 0.0, 0.0, 848, 800};
  c.right.model = DistortionModel::kEquidistant;
  c.right.k3 = -0.0392;
  c.right.k4 = 0.0068;
  c.T_right_left = SE3(SO3::Exp(Vec3(0.002, -0.006, 0.001)), Vec3(-0.0642, 0.0002, -0.0003));
  return c;
}

// Bilinear interpolation in double at the exact raw point (no quantisation, no rounding).
double FloatBilinear(const ImageView& src, double xs, double ys) {
  const int x0 = static_cast<int>(std::floor(xs)), y0 = static_cast<int>(std::floor(ys));
  const double ax = xs - x0, ay = ys - y0;
  const std::uint8_t* p = src.Row(y0) + x0;
  const double top = p[0] * (1.0 - ax) + p[1] * ax;
  const double bottom = p[src.stride] * (1.0 - ax) + p[src.stride + 1] * ax;
  return top * (1.0 - ay) + bottom * ay;
}

std::vector<std::uint8_t> Noise(int w, int h) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  for (auto& p : img) p = static_cast<std::uint8_t>(test::Rng()() & 0xff);
  return img;
}

// Two 3x3 box blurs of noise: a camera-like texture with gradients up to ~40 grey/px.
std::vector<std::uint8_t> Texture(int w, int h) {
  std::vector<std::uint8_t> img = Noise(w, h);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::uint8_t> o(img);
    for (int y = 1; y < h - 1; ++y) {
      for (int x = 1; x < w - 1; ++x) {
        int s = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) s += img[static_cast<std::size_t>((y + dy) * w + x + dx)];
        }
        o[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>((s + 4) / 9);
      }
    }
    img = o;
  }
  return img;
}

}  // namespace

TEST_CASE("the compact map's raw points are within 1/32 px of the exact map, EuRoC and fisheye") {
  const StereoCalibration calibs[2] = {test::RawCalibration(), FisheyeCalibration()};
  for (int k = 0; k < 2; ++k) {
    const StereoCalibration& calib = calibs[k];
    StereoRectification rect;
    REQUIRE_OK(ComputeStereoRectification(calib, &rect));
    const Mat3* R[2] = {&rect.R_rect_left, &rect.R_rect_right};
    const PinholeCamera* raw[2] = {&calib.left, &calib.right};
    const int w = rect.model.width, h = rect.model.height;
    for (int c = 0; c < 2; ++c) {
      RemapTable table;
      REQUIRE_OK(table.Init(rect.model, *R[c], *raw[c]));
      double worst = 0.0, sum = 0.0;
      int n = 0, unmapped = 0, missed = 0, inside = 0;
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) {
          double xs = 0.0, ys = 0.0;
          const bool exact = RectifiedToRaw(rect.model, *R[c], *raw[c], u, v, &xs, &ys);
          // Exact point inside with a margin of 1/32 px: the compact map must have a source.
          const double m = 1.0 / 32.0;
          const bool deep = exact && xs >= m && ys >= m && xs < raw[c]->width - 1 - m &&
                            ys < raw[c]->height - 1 - m;
          inside += deep ? 1 : 0;
          int x256 = 0, y256 = 0;
          const bool has = table.SourcePoint(u, v, &x256, &y256);
          if (table.valid()[static_cast<std::size_t>(v * w + u)] != (has ? 1 : 0)) ++missed;
          if (deep && !has) ++missed;
          if (!has) continue;
          if (!exact) {
            ++unmapped;
            continue;
          }
          const double e = std::max(std::fabs(x256 / 256.0 - xs), std::fabs(y256 / 256.0 - ys));
          worst = std::max(worst, e);
          sum += e;
          ++n;
        }
      }
      INFO("calibration " << k << " camera " << c << ": max " << worst << " px, mean " << sum / n
                          << " over " << n << " px (" << inside << " exact inside)");
      CHECK(unmapped == 0);
      CHECK(missed == 0);
      CHECK(n > w * h * 3 / 4);
      CHECK(worst <= 1.0 / 32.0);
    }
  }
}

TEST_CASE("the remap equals the fixed-point formula at the compact map's points, both cameras") {
  const StereoCalibration calib = test::RawCalibration();
  StereoRectification rect;
  REQUIRE_OK(ComputeStereoRectification(calib, &rect));
  const Mat3* R[2] = {&rect.R_rect_left, &rect.R_rect_right};
  const PinholeCamera* raw[2] = {&calib.left, &calib.right};
  // White noise: every tap value and every pair of neighbours occurs.
  const std::vector<std::uint8_t> src = Noise(kW, kH);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(kW * kH));
  for (int c = 0; c < 2; ++c) {
    RemapTable table;
    REQUIRE_OK(table.Init(rect.model, *R[c], *raw[c]));
    table.Apply(test::View(src, kW, kH), MutableImageView{out.data(), kW, kH, kW});
    int mismatches = 0, invalid = 0;
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * kW + u);
        int x256 = 0, y256 = 0;
        if (!table.SourcePoint(u, v, &x256, &y256)) {
          ++invalid;
          mismatches += out[i] != 0 ? 1 : 0;
        } else {
          mismatches += out[i] != FormulaPixel(test::View(src, kW, kH), x256, y256) ? 1 : 0;
        }
      }
    }
    INFO("camera " << c << ": " << invalid << " pixels without a source");
    CHECK(mismatches == 0);
    CHECK(invalid < kW * kH / 4);
  }
}

TEST_CASE("the compact map's remap differs little from the remap at the exact points") {
  const StereoCalibration calibs[2] = {test::RawCalibration(), FisheyeCalibration()};
  for (int k = 0; k < 2; ++k) {
    const StereoCalibration& calib = calibs[k];
    StereoRectification rect;
    REQUIRE_OK(ComputeStereoRectification(calib, &rect));
    const int w = rect.model.width, h = rect.model.height;
    RemapTable table;
    REQUIRE_OK(table.Init(rect.model, rect.R_rect_left, calib.left));
    const std::vector<std::uint8_t> src = Texture(calib.left.width, calib.left.height);
    const ImageView view = test::View(src, calib.left.width, calib.left.height);
    std::vector<std::uint8_t> out(static_cast<std::size_t>(w * h));
    table.Apply(view, MutableImageView{out.data(), w, h, w});
    int worst = 0, n = 0, differ = 0, validity = 0;
    double sum = 0.0;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::size_t i = static_cast<std::size_t>(v * w + u);
        const int ref = ExactPixel(rect.model, rect.R_rect_left, calib.left, view, u, v);
        if ((ref >= 0) != (table.valid()[i] == 1)) {
          ++validity;  // only within 1/32 px of the border
          continue;
        }
        if (ref < 0) continue;
        const int e = std::abs(out[i] - ref);
        worst = std::max(worst, e);
        differ += e != 0 ? 1 : 0;
        sum += e;
        ++n;
      }
    }
    // 1/32 px at a gradient of <= ~40 grey/px: one grey level of rounding at most.
    INFO("calibration " << k << ": max " << worst << ", mean " << sum / n << ", " << differ << " of " << n
                        << " px differ; validity differs at " << validity << " px");
    CHECK(worst <= 1);
    CHECK(sum / n < 0.1);
    CHECK(validity < (w + h) / 2);
  }
}

TEST_CASE("the fixed-point remap is within 1.5 grey levels of a floating-point bilinear remap") {
  const StereoCalibration calib = test::RawCalibration();
  StereoRectification rect;
  REQUIRE_OK(ComputeStereoRectification(calib, &rect));
  RemapTable table;
  REQUIRE_OK(table.Init(rect.model, rect.R_rect_left, calib.left));
  const std::vector<std::uint8_t> src = Texture(kW, kH);
  std::vector<std::uint8_t> out(static_cast<std::size_t>(kW * kH));
  table.Apply(test::View(src, kW, kH), MutableImageView{out.data(), kW, kH, kW});
  double worst = 0.0, sum = 0.0;
  int n = 0, unmapped = 0;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * kW + u);
      if (!table.valid()[i]) continue;
      double xs = 0.0, ys = 0.0;
      if (!RectifiedToRaw(rect.model, rect.R_rect_left, calib.left, u, v, &xs, &ys)) {
        ++unmapped;  // a valid pixel must have a raw point
        continue;
      }
      const double e = std::fabs(out[i] - FloatBilinear(test::View(src, kW, kH), xs, ys));
      worst = std::max(worst, e);
      sum += e;
      ++n;
    }
  }
  // Rounding to an integer costs <= 0.5; the compact map's error (<= 1/32 px, far less
  // inside) plus the 1/256 px grid (<= 1/512 px per axis), times the texture's gradient
  // (<= ~40 grey/px): at most ~1.3 more where both are largest, the mean far below.
  INFO("max " << worst << ", mean " << sum / n << " over " << n << " px");
  CHECK(unmapped == 0);
  CHECK(n > kW * kH * 9 / 10);
  CHECK(worst <= 1.5);
  CHECK(sum / n < 0.3);
}

TEST_CASE("remap border policy, both taps inside or black and invalid, exact at known shifts") {
  // Raw and rectified pinholes differ by a shift of (+0.25, +0.5) px: xs = u + 0.25,
  // ys = v + 0.5. The last column (xs = w - 0.75) and row (ys = h - 0.5) have no
  // bottom-right tap inside; everything else is valid with ax = 64, ay = 128 exactly.
  constexpr int w = 64, h = 48;
  PinholeCamera raw{500.0, 500.0, 31.5, 23.5, 0.0, 0.0, 0.0, 0.0, w, h};
  StereoPinhole rect;
  rect.fx = rect.fy = 500.0;
  rect.cx = 31.5 - 0.25;
  rect.cy = 23.5 - 0.5;
  rect.baseline = 0.1;
  rect.width = w;
  rect.height = h;
  RemapTable table;
  REQUIRE_OK(table.Init(rect, Mat3::Identity(), raw));
  // p(x, y) = x + 2 y: bilinear at (u + 0.25, v + 0.5) = u + 2 v + 1.25, rounds to u + 2 v + 1.
  std::vector<std::uint8_t> src(static_cast<std::size_t>(w * h));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) src[static_cast<std::size_t>(y * w + x)] = static_cast<std::uint8_t>(x + 2 * y);
  }
  std::vector<std::uint8_t> out(static_cast<std::size_t>(w * h), 77);
  table.Apply(test::View(src, w, h), MutableImageView{out.data(), w, h, w});
  int wrong = 0;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v * w + u);
      const bool inside = u < w - 1 && v < h - 1;
      const int expect = inside ? u + 2 * v + 1 : 0;
      wrong += (out[i] != expect || table.valid()[i] != (inside ? 1 : 0)) ? 1 : 0;
    }
  }
  CHECK(wrong == 0);
  // A saturated source: valid pixels give exactly 255, the border stays 0.
  std::fill(src.begin(), src.end(), std::uint8_t{255});
  table.Apply(test::View(src, w, h), MutableImageView{out.data(), w, h, w});
  CHECK(out[static_cast<std::size_t>(5 * w + 7)] == 255);
  CHECK(out[static_cast<std::size_t>(5 * w + w - 1)] == 0);
  CHECK(out[static_cast<std::size_t>((h - 1) * w + 3)] == 0);
  // Sizes the table cannot address are refused.
  RemapTable bad;
  PinholeCamera huge = raw;
  huge.width = 16385;
  CHECK(bad.Init(rect, Mat3::Identity(), huge).code() == StatusCode::kInvalidArgument);
  StereoPinhole wide = rect;
  wide.width = RemapTable::kMaxSide + 1;
  CHECK(bad.Init(wide, Mat3::Identity(), raw).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("strided sources remap bit-identically to dense ones, with no allocation after Init") {
  const StereoCalibration calib = test::RawCalibration();
  StereoRectification rect;
  REQUIRE_OK(ComputeStereoRectification(calib, &rect));
  RemapTable left, right;
  REQUIRE_OK(left.Init(rect.model, rect.R_rect_left, calib.left));
  REQUIRE_OK(right.Init(rect.model, rect.R_rect_right, calib.right));
  const std::vector<std::uint8_t> dense = Noise(kW, kH);
  // The same image in rows of 800 (V4L2's bytesperline) and of 753 bytes (odd).
  std::vector<std::uint8_t> wide[2];
  const int strides[2] = {800, 753};
  for (int k = 0; k < 2; ++k) {
    wide[k].assign(static_cast<std::size_t>(strides[k] * kH), 0xAB);
    for (int y = 0; y < kH; ++y) {
      std::copy_n(dense.begin() + y * kW, kW, wide[k].begin() + y * strides[k]);
    }
  }
  std::vector<std::uint8_t> a(static_cast<std::size_t>(kW * kH)), b(a.size());
  // The destination may be strided too.
  std::vector<std::uint8_t> c(static_cast<std::size_t>(kW + 5) * kH);
  int differ = 0;
  {
    alloc_guard::NoAllocScope scope;
    for (int frame = 0; frame < 4; ++frame) {
      RemapTable& t = frame % 2 == 0 ? left : right;
      t.Apply(ImageView{dense.data(), kW, kH, kW}, MutableImageView{a.data(), kW, kH, kW});
      for (int k = 0; k < 2; ++k) {
        t.Apply(ImageView{wide[k].data(), kW, kH, strides[k]}, MutableImageView{b.data(), kW, kH, kW});
        differ += a == b ? 0 : 1;
      }
      t.Apply(ImageView{dense.data(), kW, kH, kW}, MutableImageView{c.data(), kW, kH, kW + 5});
      for (int y = 0; y < kH; ++y) {
        differ += std::equal(a.begin() + y * kW, a.begin() + (y + 1) * kW, c.begin() + y * (kW + 5)) ? 0 : 1;
      }
    }
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  CHECK(differ == 0);
}
