// ImageView: a non-owning view of an 8-bit grey image in someone else's buffer.
//
// The one image type that crosses layers: drivers fill driver-owned buffers and hand out
// views (hal::StereoFrame), the front-end reads views and writes into its own buffers.
#pragma once

#include <cstddef>
#include <cstdint>

namespace swba {

struct ImageView {
  const std::uint8_t* data = nullptr;  // first pixel of row 0
  int width = 0;                       // [px]
  int height = 0;                      // [px]
  int stride = 0;                      // bytes from one row to the next (>= width)

  bool empty() const noexcept { return data == nullptr || width <= 0 || height <= 0; }
  const std::uint8_t* Row(int y) const noexcept {
    return data + static_cast<std::ptrdiff_t>(y) * stride;
  }
  std::uint8_t At(int x, int y) const noexcept { return Row(y)[x]; }
};

// The writable counterpart, for code that fills a buffer it was given.
struct MutableImageView {
  std::uint8_t* data = nullptr;
  int width = 0;
  int height = 0;
  int stride = 0;

  std::uint8_t* Row(int y) const noexcept { return data + static_cast<std::ptrdiff_t>(y) * stride; }
  ImageView View() const noexcept { return ImageView{data, width, height, stride}; }
};

}  // namespace swba
