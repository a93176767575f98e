// What the front-end hands the estimator for one frame: the features it tracked, each
// with a stable track id (which becomes a landmark id) and its rectified pixel coordinates.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

#include "common/static_vector.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/geometry/types.hpp"

namespace swba {

struct StereoObservation {
  std::uint32_t track_id = 0;  // stable across frames while the feature is tracked
  double u_left = 0.0;         // rectified left image column [px]
  double v_left = 0.0;         // rectified left image row [px] (also the right row)
  // NAN is a float: clang (-Wdouble-promotion) refuses it in a double initialiser.
  double u_right = std::numeric_limits<double>::quiet_NaN();  // rectified right image column [px]; NaN: mono (no right match)

  bool stereo() const noexcept { return std::isfinite(u_right); }
};

struct FrameObservations {
  std::int64_t timestamp_ns = 0;  // exposure time of the pair [ns, monotonic or dataset clock]
  std::uint64_t frame_index = 0;  // running index of the frame
  StaticVector<StereoObservation, kMaxFeatures> observations;
  // The front-end's own measure of the motion since its previous frame (stamped
  // motion_from_ns): X_this = motion_R X_previous + motion_t, rectified left camera
  // coordinates [m]. The estimator tries it when tracking from its prediction fails.
  bool motion_valid = false;
  std::int64_t motion_from_ns = 0;
  Mat3 motion_R = Mat3::Identity();
  Vec3 motion_t = Vec3::Zero();
};

}  // namespace swba
