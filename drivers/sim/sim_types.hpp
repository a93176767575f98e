// Plain types of the simulated rig: calibration, poses, ground-truth observations.
//
// The estimator reads these as plain data (it does not see drivers' headers, the
// application copies them across): a rectified stereo pinhole,
//   uL = fx x/z + cx, vL = fy y/z + cy, uR = fx (x - b)/z + cx,
// and camera-to-world poses of the left camera (x right, y down, z forward).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>

namespace swba::drivers {

struct StereoRigCalibration {
  double fx = 458.0;  // [px]
  double fy = 458.0;  // [px]
  double cx = 367.0;  // [px]
  double cy = 248.0;  // [px]
  double baseline_m = 0.11;  // right camera sits at +baseline along the left x axis [m]
  int width = 752;   // [px]
  int height = 480;  // [px]
};

// T_wc: maps left-camera coordinates to world coordinates (p_w = R p_c + t).
struct RigPose {
  Eigen::Quaterniond rotation_wc = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position_w = Eigen::Vector3d::Zero();  // camera centre in the world [m]

  Eigen::Matrix4d Matrix() const {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = rotation_wc.toRotationMatrix();
    m.topRightCorner<3, 1>() = position_w;
    return m;
  }
};

struct SimGroundTruth {
  std::int64_t time_ns = 0;  // the instant the pose is for: mid-exposure [ns]
  RigPose pose;              // left camera, camera-to-world
};

// One visible world point seen in both images (rectified, so vR == vL).
struct GtObservation {
  std::uint32_t track_id = 0;  // the world point's id, stable across frames
  double u_left = 0.0;   // [px]
  double v_left = 0.0;   // [px]
  double u_right = 0.0;  // [px]
  double depth_m = 0.0;  // z in the left camera [m]
};

}  // namespace swba::drivers
