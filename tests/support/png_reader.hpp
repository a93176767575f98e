// Test- and tool-side PNG loading (libspng): the product front-end never decodes files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "common/image_view.hpp"

namespace swba::test {

struct GreyImage {
  int width = 0, height = 0;  // [px]
  std::vector<std::uint8_t> pixels;  // row-major, stride = width
  ImageView View() const { return ImageView{pixels.data(), width, height, width}; }
};

// Decodes an 8-bit grey PNG (colour PNGs are converted to luma). False + message on error.
bool ReadPngGrey(const std::string& path, GreyImage* out, std::string* error);

}  // namespace swba::test
