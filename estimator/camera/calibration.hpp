// StereoCalibration: one type for every calibration source (EuRoC sensor.yaml pairs,
// KITTI calib.txt, OpenCV stereoCalibrate YAML here; Kalibr camchain.yaml and swba's own
// config in firmware_like/app/config.cpp). Raw cameras are radial-tangential or
// equidistant (estimator/camera/pinhole_camera.hpp); the front-end rectifies them.
#pragma once

#include "common/status.hpp"
#include "estimator/camera/pinhole_camera.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba {

struct StereoCalibration {
  enum class Source { kNone, kEuroc, kKitti, kOpenCv };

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
// and the element index; `out` is only written on success. A pair whose files describe
// rectified images (zero distortion, equal intrinsics, parallel axes, the right camera on
// the left's +x axis) is marked `rectified`: the front-end then passes the images through.
Status LoadEurocStereoCalibration(const char* cam0_yaml, const char* cam1_yaml,
                                  StereoCalibration* out) noexcept;

// Reads a KITTI odometry `calib.txt`: rows `P0: 12 numbers` and `P1: ...` (the label is
// optional: unlabelled files give P0 then P1). Baseline = -P1[3] / P1[0]. KITTI does
// not store the image size: pass it (from the images), or 0 x 0 to skip the checks
// that need it. Errors carry the line number.
Status LoadKittiCalibration(const char* calib_txt, int width, int height,
                            StereoCalibration* out) noexcept;

// OpenCV's two distortion families: cv::stereoCalibrate (radial-tangential with 4, 5 or 8
// coefficients) and cv::fisheye::stereoCalibrate (equidistant, 4). The file does not say
// which wrote it, so the caller does.
enum class OpenCvModel : unsigned char { kRadTan, kFisheye };

// Reads the YAML cv::FileStorage writes for a stereoCalibrate result: K1 D1 K2 D2 (or
// M1 D1 M2 D2) R T as !!opencv-matrix, camera 1 = left. R, T map left-camera coordinates
// into the right camera (p2 = R p1 + T), so T_right_left = [R | T]; T must be in metres.
// The image size comes from image_size / imageSize / image_width + image_height when the
// file has it (it must then equal width x height when those are > 0), else from width x
// height. Refuses 12/14-coefficient models, skew and |T| > 10 with the key named.
Status LoadOpenCvStereoCalibration(const char* path, OpenCvModel model, int width, int height,
                                   StereoCalibration* out) noexcept;

}  // namespace swba
