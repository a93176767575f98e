#include "firmware_like/app/mavlink_encode.hpp"

#include <cstring>

namespace swba::mavlink {
namespace {

// Little-endian writers (the wire order of MAVLink), independent of the host's order.
std::uint8_t* PutU64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) *p++ = static_cast<std::uint8_t>(v >> (8 * i));
  return p;
}
std::uint8_t* PutF32(std::uint8_t* p, float f) noexcept {
  std::uint32_t v = 0;
  static_assert(sizeof(v) == sizeof(f), "IEEE-754 binary32 float");
  std::memcpy(&v, &f, sizeof(v));
  for (int i = 0; i < 4; ++i) *p++ = static_cast<std::uint8_t>(v >> (8 * i));
  return p;
}
std::uint8_t* PutF32s(std::uint8_t* p, const float* f, int n) noexcept {
  for (int i = 0; i < n; ++i) p = PutF32(p, f[i]);
  return p;
}

}  // namespace

std::uint16_t Crc16Mcrf4xx(const std::uint8_t* data, std::size_t n, std::uint16_t crc) noexcept {
  // The byte-wise form of the reflected 0x1021 CRC that MAVLink's checksum.h defines.
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t t = static_cast<std::uint8_t>(data[i] ^ static_cast<std::uint8_t>(crc & 0xFFu));
    t = static_cast<std::uint8_t>(t ^ static_cast<std::uint8_t>(t << 4));
    crc = static_cast<std::uint16_t>((crc >> 8) ^ (static_cast<std::uint16_t>(t) << 8) ^
                                     (static_cast<std::uint16_t>(t) << 3) ^ (t >> 4));
  }
  return crc;
}

std::size_t PackOdometryPayload(const Odometry& m, std::uint8_t* out) noexcept {
  std::uint8_t* p = PutU64(out, m.time_usec);
  p = PutF32(p, m.x);
  p = PutF32(p, m.y);
  p = PutF32(p, m.z);
  p = PutF32s(p, m.q, 4);
  p = PutF32(p, m.vx);
  p = PutF32(p, m.vy);
  p = PutF32(p, m.vz);
  p = PutF32(p, m.rollspeed);
  p = PutF32(p, m.pitchspeed);
  p = PutF32(p, m.yawspeed);
  p = PutF32s(p, m.pose_covariance, 21);
  p = PutF32s(p, m.velocity_covariance, 21);
  *p++ = m.frame_id;
  *p++ = m.child_frame_id;
  *p++ = m.reset_counter;
  *p++ = m.estimator_type;
  *p++ = static_cast<std::uint8_t>(m.quality);
  std::size_t n = static_cast<std::size_t>(p - out);
  // MAVLink 2: trailing zero bytes are not sent (the receiver fills them back in); the
  // first byte always is.
  while (n > 1 && out[n - 1] == 0) --n;
  return n;
}

std::size_t EncodeOdometry(const Odometry& m, std::uint8_t seq, std::uint8_t system_id,
                           std::uint8_t component_id, std::uint8_t* out) noexcept {
  const std::size_t len = PackOdometryPayload(m, out + kHeaderBytes);
  out[0] = kMagicV2;
  out[1] = static_cast<std::uint8_t>(len);
  out[2] = 0;  // incompat_flags: not signed
  out[3] = 0;  // compat_flags
  out[4] = seq;
  out[5] = system_id;
  out[6] = component_id;
  out[7] = static_cast<std::uint8_t>(kOdometryId & 0xFFu);
  out[8] = static_cast<std::uint8_t>((kOdometryId >> 8) & 0xFFu);
  out[9] = static_cast<std::uint8_t>((kOdometryId >> 16) & 0xFFu);
  std::uint16_t crc = Crc16Mcrf4xx(out + 1, kHeaderBytes - 1 + len);
  crc = Crc16Mcrf4xx(&kOdometryCrcExtra, 1, crc);
  out[kHeaderBytes + len] = static_cast<std::uint8_t>(crc & 0xFFu);
  out[kHeaderBytes + len + 1] = static_cast<std::uint8_t>(crc >> 8);
  return kHeaderBytes + len + kChecksumBytes;
}

}  // namespace swba::mavlink
