// Live pose output to a flight controller: MAVLink 2 ODOMETRY over UDP.
//
// Init (Open) makes a non-blocking IPv4 UDP socket and the destination address; nothing
// later allocates or blocks. Per published frame (Publish), paced by stream time at
// mavlink.rate_hz: the pose of the body in the local frame and its covariance
// (mavlink_frames.hpp), the velocity from this pose and the previous frame's, the
// quality from the pose's state, the reset counter, into one packet (mavlink_encode.hpp),
// sent with sendto(MSG_DONTWAIT). A full socket buffer (EAGAIN, ENOBUFS) drops the packet
// and counts it; any other error is counted too; the loop goes on either way.
//
// Fields (docs/deployment.md, "Flight controller"):
//   time_usec     the left image's stamp [us] (the board clock: monotonic since boot)
//   frame_id      mavlink.frame: MAV_FRAME_LOCAL_NED (1) or MAV_FRAME_LOCAL_FRD (20)
//   child_frame_id MAV_FRAME_BODY_FRD (12): the velocity is in body axes
//   x y z q       the body in the local frame (the body at the first published pose)
//   vx vy vz      (p_k - p_(k-1)) / dt rotated into the body at k [m/s], k-1 the previous
//                 frame (published or not); rollspeed,
//                 pitchspeed, yawspeed Log(R_(k-1)^T R_k) / dt [rad/s]: the estimator has no
//                 velocity state, so both come from the last two poses; NaN
//                 when there is no previous pose since the last reset
//   pose_covariance  the estimator's covariance in (x y z roll pitch yaw); NaN first
//                 element when unknown (degraded or initial poses, pitch at +-90 degrees)
//   velocity_covariance  NaN first element: not estimated
//   reset_counter the estimator's re-initialisations, modulo 256
//   estimator_type MAV_ESTIMATOR_TYPE_VISION (2)
//   quality       good 100, initial 0 (unknown), degraded -1 (failed: a motion-model
//                 prediction, not a measurement)
#pragma once

#include <netinet/in.h>

#include <cstdint>

#include "common/status.hpp"
#include "estimator/window/sliding_window.hpp"
#include "firmware_like/app/mavlink_config.hpp"
#include "firmware_like/app/mavlink_encode.hpp"

namespace swba::app {

struct MavlinkHealth {
  std::uint64_t sent = 0;      // packets the socket took
  std::uint64_t dropped = 0;   // the socket buffer was full (EAGAIN, EWOULDBLOCK, ENOBUFS)
  std::uint64_t errors = 0;    // other send errors (no route, refused, ...)
  std::uint64_t no_covariance = 0;  // packets with pose_covariance unknown (NaN)
};

class MavlinkOutput {
 public:
  MavlinkOutput() noexcept = default;
  MavlinkOutput(const MavlinkOutput&) = delete;
  MavlinkOutput& operator=(const MavlinkOutput&) = delete;
  ~MavlinkOutput() { Close(); }

  // Init: validates the address, opens the socket. T_raw_rect maps the estimator's
  // (rectified) camera coordinates into the raw left camera's, whose pose is published.
  // Disabled config: nothing is opened and Publish is a no-op.
  Status Open(const MavlinkConfig& config, const SE3& T_raw_rect) noexcept;
  void Close() noexcept;
  bool enabled() const noexcept { return fd_ >= 0; }

  // One published frame: T_wc is the raw left camera's pose, `res` the estimator's result
  // (quality, covariance in rectified camera coordinates), `reinitialisations` the count so
  // far. Sends when the stream time reached the next slot of rate_hz.
  void Publish(std::int64_t t_ns, const SE3& T_wc, const FrameResult& res,
               std::uint64_t reinitialisations) noexcept;

  const MavlinkHealth& health() const noexcept { return health_; }
  // The last message built (sent or dropped), and its packet.
  const mavlink::Odometry& last_message() const noexcept { return msg_; }
  const std::uint8_t* last_packet() const noexcept { return packet_; }
  std::size_t last_packet_size() const noexcept { return packet_size_; }

 private:
  void Fill(std::int64_t t_ns, const SE3& T_wc, const FrameResult& res,
            std::uint64_t reinitialisations) noexcept;

  MavlinkConfig config_;
  int fd_ = -1;
  sockaddr_in dest_{};
  SE3 T_raw_rect_;
  SE3 T_local_world_;
  bool have_local_ = false;
  SE3 last_T_lb_;  // the previous published body pose, for the velocity
  std::int64_t last_t_ns_ = 0;
  bool have_last_ = false;
  std::uint64_t last_reinit_ = 0;
  std::int64_t next_send_ns_ = 0;
  bool have_next_ = false;
  std::uint8_t seq_ = 0;
  mavlink::Odometry msg_;
  std::uint8_t packet_[mavlink::kMaxOdometryPacket] = {};
  std::size_t packet_size_ = 0;
  MavlinkHealth health_;
};

}  // namespace swba::app
