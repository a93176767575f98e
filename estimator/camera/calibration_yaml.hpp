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
  double distortion[4];   // radial-tangential: k1, k2, p1, p2; equidistant: k1, k2, k3, k4
  bool equidistant;       // distortion_model: equidistant (else radial-tangential)
  double rate_hz;         // 0 when absent
};

Status ReadEurocCameraYaml(const char* path, EurocCameraYaml* out) noexcept;

// The raw fields of an OpenCV stereoCalibrate / fisheye::stereoCalibrate result as
// cv::FileStorage writes it: K1 D1 K2 D2 (or M1 D1 M2 D2) R T and, when present, the image
// size. Matrices are row-major; every number is finite (checked while reading).
struct OpenCvStereoYaml {
  double K[2][9];         // camera matrices [fx 0 cx; 0 fy cy; 0 0 1] [px]
  double D[2][8];         // distortion, the first n_dist[i] used
  int n_dist[2];          // 4, 5, 8, 12 or 14 elements as written (the caller checks the model)
  double R[9];            // rotation camera 1 -> camera 2
  double T[3];            // translation camera 1 -> camera 2 (units of the target squares)
  int size[2];            // width, height [px]; 0 x 0 when the file does not say
};

Status ReadOpenCvStereoYaml(const char* path, OpenCvStereoYaml* out) noexcept;

}  // namespace swba
