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

struct StereoPairImages {
  std::int64_t timestamp_ns = 0;
  GreyImage left, right;
};

// EuRoC/ASL: the pairs of mav0/cam0 and mav0/cam1 with equal timestamps whose files both
// exist (cam1/data.csv lists rows whose files are missing: those are skipped and counted).
// At most max_pairs (0: all). False + message when the folder or a PNG is unreadable.
bool LoadEurocPairs(const std::string& root, std::size_t max_pairs,
                    std::vector<StereoPairImages>* out, int* skipped, std::string* error);

// KITTI odometry: image_l/NNNNNN.png + image_r/NNNNNN.png, timestamps 0.1 s apart.
bool LoadKittiPairs(const std::string& root, std::size_t max_pairs,
                    std::vector<StereoPairImages>* out, std::string* error);

// Decodes an 8-bit grey PNG (colour PNGs are converted to luma). False + message on error.
bool ReadPngGrey(const std::string& path, GreyImage* out, std::string* error);

}  // namespace swba::test
