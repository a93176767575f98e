// Private to estimator/camera: the raw fields of one EuRoC/ASL sensor.yaml, read by
// calibration_yaml.cpp (the cv::FileStorage exception boundary) and checked by
// calibration.cpp.
#pragma once

#include "common/status.hpp"

namespace swba {

struct EurocCameraYaml {
  double T_BS[16];        // row-major 4x4, sensor -> body
  int resolution[2];      // width, height [px]
  double intrinsics[4];   // fu, fv, cu, cv [px]
  double distortion[4];   // k1, k2, p1, p2
  double rate_hz;         // 0 when absent
};

Status ReadEurocCameraYaml(const char* path, EurocCameraYaml* out) noexcept;

}  // namespace swba
