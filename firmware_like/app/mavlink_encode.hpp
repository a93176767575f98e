// MAVLink v2 framing of the ODOMETRY message (id 331), self-contained (std only).
//
// Packet (MAVLink 2, unsigned):
//   0xFD | len | incompat_flags | compat_flags | seq | sysid | compid | msgid (3 bytes, LE)
//   | payload (len bytes) | checksum (2 bytes, LE)
// len is the payload with its trailing zero bytes removed (MAVLink 2 truncation; at least
// one byte is kept). The checksum is CRC-16/MCRF4XX (the X.25 CRC of MAVLink: polynomial
// 0x1021 reflected, initial 0xFFFF, no final xor) over the header without its 0xFD, the
// truncated payload, and then the message's CRC_EXTRA byte, which is the CRC of the message
// definition (its name and base fields) folded to 8 bits: a sender and a receiver built from
// different definitions of the message reject each other's packets.
//
// ODOMETRY's payload in wire order: the base fields sorted by type size (stable), then the
// extension fields in definition order:
//   offset   0  uint64 time_usec
//            8  float  x, y, z, q[4] (w, x, y, z), vx, vy, vz, rollspeed, pitchspeed,
//                      yawspeed, pose_covariance[21], velocity_covariance[21]
//          228  uint8  frame_id, child_frame_id
//          230  uint8  reset_counter, estimator_type   (extensions)
//          232  int8   quality                         (extension)
// CRC_EXTRA 91 (computed over the base fields only: the extensions do not change it).
// Checked against node-mavlink's decoder by the mavlink_node_decode test.
#pragma once

#include <cstddef>
#include <cstdint>

namespace swba::mavlink {

constexpr std::uint8_t kMagicV2 = 0xFD;
constexpr std::uint32_t kOdometryId = 331;
constexpr std::uint8_t kOdometryCrcExtra = 91;
constexpr std::size_t kOdometryPayloadBytes = 233;
constexpr std::size_t kHeaderBytes = 10;
constexpr std::size_t kChecksumBytes = 2;
constexpr std::size_t kMaxOdometryPacket = kHeaderBytes + kOdometryPayloadBytes + kChecksumBytes;  // 245

// MAV_FRAME and MAV_ESTIMATOR_TYPE values used here (common.xml).
constexpr std::uint8_t kFrameLocalNed = 1;
constexpr std::uint8_t kFrameBodyFrd = 12;
constexpr std::uint8_t kFrameLocalFrd = 20;
constexpr std::uint8_t kEstimatorVision = 2;

// The ODOMETRY fields, as the message defines them (units in the message's definition).
struct Odometry {
  std::uint64_t time_usec = 0;        // [us]
  float x = 0.0f, y = 0.0f, z = 0.0f;  // [m] in frame_id
  float q[4] = {1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z: child frame to frame_id
  float vx = 0.0f, vy = 0.0f, vz = 0.0f;  // [m/s] in child_frame_id
  float rollspeed = 0.0f, pitchspeed = 0.0f, yawspeed = 0.0f;  // [rad/s]
  float pose_covariance[21] = {};      // upper triangle, row-major (x y z roll pitch yaw)
  float velocity_covariance[21] = {};  // upper triangle, row-major (vx vy vz p q r)
  std::uint8_t frame_id = kFrameLocalNed;
  std::uint8_t child_frame_id = kFrameBodyFrd;
  std::uint8_t reset_counter = 0;
  std::uint8_t estimator_type = kEstimatorVision;
  std::int8_t quality = 0;             // [%] -1 failed, 0 unknown, 1 worst .. 100 best
};

// CRC-16/MCRF4XX, continuing from `crc` (0xFFFF to start).
std::uint16_t Crc16Mcrf4xx(const std::uint8_t* data, std::size_t n, std::uint16_t crc = 0xFFFF) noexcept;

// Serialises the payload in wire order into out[kOdometryPayloadBytes]; returns its length
// after the trailing-zero truncation (>= 1).
std::size_t PackOdometryPayload(const Odometry& m, std::uint8_t* out) noexcept;

// A whole MAVLink 2 packet into out[kMaxOdometryPacket]; returns its size in bytes.
std::size_t EncodeOdometry(const Odometry& m, std::uint8_t seq, std::uint8_t system_id,
                           std::uint8_t component_id, std::uint8_t* out) noexcept;

}  // namespace swba::mavlink
