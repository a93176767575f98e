#include "drivers/linux/monotonic_clock.hpp"

#include <time.h>

namespace swba::drivers {

std::int64_t MonotonicClock::NowNs() const noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace swba::drivers
