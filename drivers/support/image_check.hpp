// A cheap health check of a delivered image: black (lens cap, failed exposure) or
// saturated (blinded, wrong gain). Reads one pixel in 64 so it costs microseconds.
#pragma once

#include <cstdint>

#include "common/image_view.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

constexpr int kBlackMeanThreshold = 3;        // mean grey below this: black [0..255]
constexpr int kSaturatedMeanThreshold = 252;  // mean grey above this: saturated

inline std::uint32_t CheckImage(const ImageView& image) noexcept {
  if (image.empty()) return hal::kImageBlack;
  std::uint64_t sum = 0;
  std::uint64_t n = 0;
  for (int y = 0; y < image.height; y += 8) {
    const std::uint8_t* row = image.Row(y);
    for (int x = 0; x < image.width; x += 8) {
      sum += row[x];
      ++n;
    }
  }
  const std::uint64_t mean = sum / n;
  if (mean < static_cast<std::uint64_t>(kBlackMeanThreshold)) return hal::kImageBlack;
  if (mean > static_cast<std::uint64_t>(kSaturatedMeanThreshold)) return hal::kImageSaturated;
  return hal::kImageOk;
}

}  // namespace swba::drivers
