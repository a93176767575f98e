// The product's RemapTable against two references built from the same point map
// (RectifiedToRaw), on real images, in one run:
//   - a floating-point bilinear remap (double coordinates and weights, no rounding): the
//     accuracy reference, max and mean |difference| in grey levels over the valid pixels;
//   - the dense-table remap the product used before the compact map (a 7-byte entry per
//     pixel at the exact point, the same gather and blend): the speed reference, a ratio
//     measured in the same run (the machine is shared: no absolute figure holds), and the
//     output the compact map is compared with.
#pragma once

#include <string>
#include <vector>

#include "estimator/camera/calibration.hpp"
#include "estimator/frontend/rectifier.hpp"
#include "png_reader.hpp"

namespace swba::bench {

struct RemapCompareResult {
  double max_abs_table = 0.0, mean_abs_table = 0.0;    // product table vs float [grey]
  double max_abs_scalar = 0.0, mean_abs_scalar = 0.0;  // previous dense table vs float [grey]
  std::size_t differ_from_scalar = 0;                  // pixels where product != previous
  int max_from_scalar = 0;                             // max |product - previous| [grey]
  std::size_t pixels = 0;                              // valid pixels compared
  double table_ns_per_px = 0.0, scalar_ns_per_px = 0.0;  // thread CPU time, best of passes
};

// Remaps both images of every pair through the tables of `rect` (left and right) with
// all three implementations; `passes` timing passes per image (the fastest counts).
// False + message when a table does not build.
bool CompareRemaps(const frontend::StereoRectification& rect, const StereoCalibration& calib,
                   const std::vector<test::StereoPairImages>& pairs, int passes,
                   RemapCompareResult* out, std::string* error);

// Prints the figures of one data set.
void PrintRemapComparison(const char* name, const RemapCompareResult& r);

}  // namespace swba::bench
