// The mavlink.* keys of the config (docs/configuration.md, "mavlink"): live pose output
// to a flight controller (mavlink_output.hpp).
#pragma once

#include <cstdint>

#include "estimator/geometry/se3.hpp"

namespace swba::app {

enum class MavlinkFrame : std::uint8_t { kLocalNed, kLocalFrd };

struct MavlinkConfig {
  bool enabled = false;                 // send ODOMETRY
  char address[16] = "127.0.0.1";       // destination, IPv4 dotted quad
  std::uint32_t port = 14540;           // destination UDP port [1, 65535]
  double rate_hz = 30.0;                // at most this many messages per second of stream time (0, 1000]
  std::uint32_t system_id = 1;          // MAVLink sysid of swba [1, 255]
  std::uint32_t component_id = 197;     // MAVLink compid (197: MAV_COMP_ID_VISUAL_INERTIAL_ODOMETRY) [1, 255]
  MavlinkFrame frame = MavlinkFrame::kLocalNed;  // frame_id of the pose
  // Left camera -> body FRD (x forward, y right, z down). Default: a forward-looking camera
  // at the body origin (camera z forward = body x, camera x right = body y, camera y down = body z).
  SE3 T_body_camera = SE3(SO3::FromQuaternion(Quat(0.5, 0.5, 0.5, 0.5)), Vec3::Zero());
};

}  // namespace swba::app
