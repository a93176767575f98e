// Conversions from what a V4L2 device delivers to the 8-bit grey every driver hands out.
// Pure functions (no device), so every format is unit-tested on the host.
//
// Raw Bayer (SRGGB8, SBGGR8, SGRBG8, SGBRG8) becomes the green plane: a green site keeps its
// sample, a red or blue site takes the rounded mean of its axial neighbours (all green in a
// Bayer mosaic; 2 to 4 of them, fewer at the image border), i.e. the green step of bilinear
// demosaicing. Why green and not a 2x2 average of R, G, G, B: a 2x2 box at full resolution
// moves every pixel by half a pixel right and down (its centre is at x + 1/2, y + 1/2), which
// would shift the principal point of a calibration made on the sensor's grid; the green plane
// keeps the grid, is sampled twice as densely as red or blue and carries most of the luminance
// a tracker sees. The price: the image is green's spectral response, not luma.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

// The bytes one line of `width` pixels needs (the converter reads no further):
// Y10P packs 4 pixels in 5 bytes (4 high bytes, then one of the 2-bit remainders).
inline std::size_t MinLineBytes(hal::PixelFormat format, std::size_t width) noexcept {
  switch (format) {
    case hal::PixelFormat::kGrey8:
    case hal::PixelFormat::kBayerRggb8:
    case hal::PixelFormat::kBayerBggr8:
    case hal::PixelFormat::kBayerGrbg8:
    case hal::PixelFormat::kBayerGbrg8: return width;
    case hal::PixelFormat::kY10p: return width / 4 * 5 + width % 4;
    case hal::PixelFormat::kY10:
    case hal::PixelFormat::kY12:
    case hal::PixelFormat::kY16:
    case hal::PixelFormat::kY16Be:
    case hal::PixelFormat::kYuyv: return 2 * width;
  }
  return 2 * width;
}

namespace pixel_convert_detail {

// True at the green sites of an 8-bit Bayer format: RGGB/BGGR have green where x + y is
// odd, GRBG/GBRG where it is even.
inline bool IsGreen(hal::PixelFormat format, std::size_t x, std::size_t y) noexcept {
  const std::size_t phase =
      (format == hal::PixelFormat::kBayerGrbg8 || format == hal::PixelFormat::kBayerGbrg8) ? 1 : 0;
  return ((x + y + phase) & 1u) == 1u;
}

// One output row of the green plane; up/down null at the first/last row.
inline void BayerGreenRow(hal::PixelFormat format, const std::uint8_t* up, const std::uint8_t* row,
                          const std::uint8_t* down, std::size_t w, std::size_t y, std::uint8_t* dst) noexcept {
  for (std::size_t x = 0; x < w; ++x) {
    if (IsGreen(format, x, y)) {
      dst[x] = row[x];
      continue;
    }
    unsigned sum = 0, n = 0;
    if (x > 0) sum += row[x - 1], ++n;
    if (x + 1 < w) sum += row[x + 1], ++n;
    if (up != nullptr) sum += up[x], ++n;
    if (down != nullptr) sum += down[x], ++n;
    dst[x] = n == 0 ? row[x] : static_cast<std::uint8_t>((sum + n / 2) / n);  // 1x1: no green at all
  }
}

}  // namespace pixel_convert_detail

// src: one frame, rows bytes_per_line apart, src_bytes valid bytes. out: width x height.
//   GREY    copied row by row (bytes_per_line may exceed width)
//   Y10     little-endian 16-bit words holding 10 bits: value >> 2
//   Y10P    MIPI RAW10: bytes 0-3 of each 5-byte group are pixels 0-3's high 8 bits: kept
//   Y12     little-endian 16-bit words holding 12 bits: value >> 4
//   Y16     little-endian 16-bit words: value >> 8 (the top byte)
//   Y16_BE  big-endian 16-bit words: the first byte (the top byte)
//   YUYV    Y0 U Y1 V: the Y bytes (luma) are kept
//   SRGGB8, SBGGR8, SGRBG8, SGBRG8  the green plane (see the top of this file)
inline Status ConvertToGrey(hal::PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
                            std::size_t bytes_per_line, MutableImageView out) noexcept {
  if (src == nullptr || out.data == nullptr || out.width <= 0 || out.height <= 0) {
    return Status(StatusCode::kInvalidArgument, "null or empty image");
  }
  const std::size_t w = static_cast<std::size_t>(out.width);
  const std::size_t h = static_cast<std::size_t>(out.height);
  const std::size_t min_line = MinLineBytes(format, w);
  if (bytes_per_line < min_line) return Status(StatusCode::kInvalidArgument, "bytes per line below the width");
  // src_bytes >= (h - 1) * bytes_per_line + min_line, without the product wrapping: a driver
  // can report any bytes_per_line, and size_t is 32 bits on armhf (found by tests/fuzz).
  if (src_bytes < min_line || (h > 1 && bytes_per_line > (src_bytes - min_line) / (h - 1))) {
    return Status(StatusCode::kDataLoss, "frame shorter than its format (truncated buffer)");
  }
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* row = src + y * bytes_per_line;
    std::uint8_t* dst = out.Row(static_cast<int>(y));
    switch (format) {
      case hal::PixelFormat::kGrey8:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[x];
        break;
      case hal::PixelFormat::kY10:
        for (std::size_t x = 0; x < w; ++x) {
          const unsigned v = static_cast<unsigned>(row[2 * x]) | (static_cast<unsigned>(row[2 * x + 1]) << 8);
          dst[x] = static_cast<std::uint8_t>((v & 0x3ffu) >> 2);
        }
        break;
      case hal::PixelFormat::kY10p:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[x / 4 * 5 + x % 4];
        break;
      case hal::PixelFormat::kY12:
        for (std::size_t x = 0; x < w; ++x) {
          const unsigned v = static_cast<unsigned>(row[2 * x]) | (static_cast<unsigned>(row[2 * x + 1]) << 8);
          dst[x] = static_cast<std::uint8_t>((v & 0xfffu) >> 4);
        }
        break;
      case hal::PixelFormat::kY16:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x + 1];
        break;
      case hal::PixelFormat::kY16Be:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x];
        break;
      case hal::PixelFormat::kYuyv:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x];
        break;
      case hal::PixelFormat::kBayerRggb8:
      case hal::PixelFormat::kBayerBggr8:
      case hal::PixelFormat::kBayerGrbg8:
      case hal::PixelFormat::kBayerGbrg8:
        pixel_convert_detail::BayerGreenRow(format, y > 0 ? row - bytes_per_line : nullptr, row,
                                            y + 1 < h ? row + bytes_per_line : nullptr, w, y, dst);
        break;
    }
  }
  return Status::Ok();
}

// Reopen backoff after a device vanished: doubles from initial up to max [ns].
inline std::int64_t NextBackoffNs(std::int64_t current_ns, std::int64_t initial_ns, std::int64_t max_ns) noexcept {
  if (current_ns <= 0) return initial_ns;
  const std::int64_t next = current_ns > max_ns / 2 ? max_ns : current_ns * 2;
  return next > max_ns ? max_ns : next;
}

}  // namespace swba::drivers
