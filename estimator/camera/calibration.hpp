// StereoCalibration: one type for every calibration source (EuRoC sensor.yaml pairs,
// KITTI calib.txt, later Kalibr camchain.yaml and swba's own config).
#pragma once

#include "common/status.hpp"
#include "estimator/camera/pinhole_camera.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba {

struct StereoCalibration {
  enum class Source { kNone, kEuroc, kKitti };

  Source source = Source::kNone;
  PinholeCamera left;   // raw left (cam0) intrinsics and distortion
  PinholeCamera right;  // raw right (cam1) intrinsics and distortion
  SE3 T_body_left;      // left camera -> body (EuRoC T_BS of cam0); identity if unknown
  SE3 T_body_right;     // right camera -> body (EuRoC T_BS of cam1); identity if unknown
  SE3 T_right_left;     // left camera coordinates -> right camera coordinates
  double rate_hz = 0.0; // nominal frame rate [Hz]; 0 if the source does not say
  // True when the images are already rectified (KITTI): zero distortion, identical
  // intrinsics, T_right_left a pure translation along -x. Then Rectified() is the
  // model the estimator uses; otherwise the front-end computes it.
  bool rectified = false;

  double Baseline() const noexcept { return T_right_left.translation().norm(); }
  // The stereo model of already rectified images. Asserts `rectified`.
  StereoPinhole Rectified() const noexcept;
  Status Validate() const noexcept;
};

// Reads a pair of EuRoC/ASL `sensor.yaml` files (cam0 = left, cam1 = right) through
// cv::FileStorage. Errors name the file side ("cam0"/"cam1" is the caller's), the key
// and the element index; `out` is only written on success.
Status LoadEurocStereoCalibration(const char* cam0_yaml, const char* cam1_yaml,
                                  StereoCalibration* out) noexcept;

// Reads a KITTI odometry `calib.txt`: rows `P0: 12 numbers` and `P1: ...` (the label is
// optional: unlabelled files give P0 then P1). Baseline = -P1[3] / P1[0]. KITTI does
// not store the image size: pass it (from the images), or 0 x 0 to skip the checks
// that need it. Errors carry the line number.
Status LoadKittiCalibration(const char* calib_txt, int width, int height,
                            StereoCalibration* out) noexcept;

}  // namespace swba
