// hal::OdometrySource: optional wheel odometry for boards that have it.
#pragma once

#include <cstdint>

#include "common/status.hpp"

namespace swba::hal {

struct OdometrySample {
  std::int64_t time_ns = 0;     // CLOCK_MONOTONIC [ns]
  double forward_speed = 0.0;   // [m/s]
  double yaw_rate = 0.0;        // [rad/s]
};

class OdometrySource {
 public:
  virtual ~OdometrySource() = default;
  // Oldest unread sample; kTimeout when none arrived within timeout_ns [ns].
  virtual Status WaitSample(std::int64_t timeout_ns, OdometrySample* out) noexcept = 0;
};

}  // namespace swba::hal
