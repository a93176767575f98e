// Conversions from what a V4L2 device delivers to the 8-bit grey every driver hands out.
// Pure functions (no device), so every format is unit-tested on the host.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

// Bytes per pixel of a delivered format.
inline int BytesPerPixel(hal::PixelFormat format) noexcept {
  return format == hal::PixelFormat::kGrey8 ? 1 : 2;
}

// src: one frame, rows bytes_per_line apart, src_bytes valid bytes. out: width x height.
//   GREY  copied row by row (bytes_per_line may exceed width)
//   Y10   little-endian 16-bit words holding 10 bits: value >> 2
//   Y16   little-endian 16-bit words: value >> 8 (the top byte)
//   YUYV  Y0 U Y1 V: the Y bytes (luma) are kept
inline Status ConvertToGrey(hal::PixelFormat format, const std::uint8_t* src, std::size_t src_bytes,
                            std::size_t bytes_per_line, MutableImageView out) noexcept {
  if (src == nullptr || out.data == nullptr || out.width <= 0 || out.height <= 0) {
    return Status(StatusCode::kInvalidArgument, "null or empty image");
  }
  const std::size_t w = static_cast<std::size_t>(out.width);
  const std::size_t h = static_cast<std::size_t>(out.height);
  const std::size_t min_line = w * static_cast<std::size_t>(BytesPerPixel(format));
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
      case hal::PixelFormat::kY16:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x + 1];
        break;
      case hal::PixelFormat::kYuyv:
        for (std::size_t x = 0; x < w; ++x) dst[x] = row[2 * x];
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
