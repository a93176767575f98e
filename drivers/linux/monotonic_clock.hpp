// hal::Clock on CLOCK_MONOTONIC (the clock V4L2 and gpiod timestamps use).
#pragma once

#include "hal/clock.hpp"

namespace swba::drivers {

class MonotonicClock final : public hal::Clock {
 public:
  std::int64_t NowNs() const noexcept override;
};

}  // namespace swba::drivers
