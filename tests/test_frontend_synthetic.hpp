// Synthetic images for the front-end tests: a continuous texture (a sum of Gaussian blobs)
// that can be rendered at any sub-pixel shift, checkerboards, and calibrations.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "common/image_view.hpp"
#include "estimator/camera/calibration.hpp"

namespace swba::test {

struct Blob {
  double x, y, sigma, amplitude;
};

class BlobTexture {
 public:
  BlobTexture(int width, int height, int count, std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(-10.0, width + 10.0), uy(-10.0, height + 10.0),
        us(2.0, 5.0), ua(-90.0, 90.0);
    for (int i = 0; i < count; ++i) blobs_.push_back({ux(rng), uy(rng), us(rng), ua(rng)});
  }
  double Eval(double x, double y) const {
    double v = 128.0;
    for (const Blob& b : blobs_) {
      const double dx = x - b.x, dy = y - b.y, r = 4.0 * b.sigma;
      if (dx > r || dx < -r || dy > r || dy < -r) continue;
      v += b.amplitude * std::exp(-(dx * dx + dy * dy) / (2.0 * b.sigma * b.sigma));
    }
    return v < 0.0 ? 0.0 : (v > 255.0 ? 255.0 : v);
  }
  // Image(x, y) = texture(x + sx, y + sy): content moves by (-sx, -sy). Each blob is added
  // over its own box only, in the same order and with the same arithmetic as Eval, so the
  // image is bit-identical to evaluating every pixel (and ~100x faster on 1300 blobs).
  std::vector<std::uint8_t> Render(int width, int height, double sx, double sy) const {
    std::vector<double> acc(static_cast<std::size_t>(width * height), 128.0);
    for (const Blob& b : blobs_) {
      const double r = 4.0 * b.sigma;
      const int x0 = std::max(0, static_cast<int>(std::floor(b.x - sx - r)) - 1);
      const int x1 = std::min(width - 1, static_cast<int>(std::ceil(b.x - sx + r)) + 1);
      const int y0 = std::max(0, static_cast<int>(std::floor(b.y - sy - r)) - 1);
      const int y1 = std::min(height - 1, static_cast<int>(std::ceil(b.y - sy + r)) + 1);
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const double dx = (x + sx) - b.x, dy = (y + sy) - b.y;
          if (dx > r || dx < -r || dy > r || dy < -r) continue;
          acc[static_cast<std::size_t>(y * width + x)] +=
              b.amplitude * std::exp(-(dx * dx + dy * dy) / (2.0 * b.sigma * b.sigma));
        }
      }
    }
    std::vector<std::uint8_t> img(acc.size());
    for (std::size_t i = 0; i < acc.size(); ++i) {
      const double v = acc[i] < 0.0 ? 0.0 : (acc[i] > 255.0 ? 255.0 : acc[i]);
      img[i] = static_cast<std::uint8_t>(std::lround(v));
    }
    return img;
  }

 private:
  std::vector<Blob> blobs_;
};

inline ImageView View(const std::vector<std::uint8_t>& img, int width, int height) {
  return ImageView{img.data(), width, height, width};
}

// A rectified (pass-through) calibration like KITTI's, for synthetic pairs.
inline StereoCalibration RectifiedCalibration(int width, int height, double f, double baseline) {
  StereoCalibration c;
  c.source = StereoCalibration::Source::kKitti;
  c.rectified = true;
  for (PinholeCamera* cam : {&c.left, &c.right}) {
    cam->fx = f;
    cam->fy = f;
    cam->cx = 0.5 * (width - 1);
    cam->cy = 0.5 * (height - 1);
    cam->width = width;
    cam->height = height;
  }
  c.T_right_left = SE3(SO3(), Vec3(-baseline, 0.0, 0.0));
  return c;
}

// A raw, distorted, slightly misaligned pair like EuRoC's.
inline StereoCalibration RawCalibration() {
  StereoCalibration c;
  c.source = StereoCalibration::Source::kEuroc;
  c.rectified = false;
  c.left = PinholeCamera{458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907,
                         0.00019359, 1.76187114e-05, 752, 480};
  c.right = PinholeCamera{457.587, 456.134, 379.999, 255.238, -0.28368365, 0.07451284,
                          -0.00010473, -3.55590700e-05, 752, 480};
  c.T_right_left = SE3(SO3::Exp(Vec3(0.004, -0.012, 0.0025)), Vec3(-0.1100, 0.0004, -0.0009));
  return c;
}

}  // namespace swba::test
