// SimClock: virtual monotonic time. The simulated rig moves it; nothing waits in real time.
#pragma once

#include <cstdint>

#include "hal/clock.hpp"

namespace swba::drivers {

class SimClock final : public hal::Clock {
 public:
  explicit SimClock(std::int64_t start_ns = 1000000000) noexcept : now_ns_(start_ns) {}
  std::int64_t NowNs() const noexcept override { return now_ns_; }
  // Moves time forward to t_ns [ns]; a request to go backwards is ignored (monotonic).
  void Set(std::int64_t t_ns) noexcept {
    if (t_ns > now_ns_) now_ns_ = t_ns;
  }
  // Starts time over (a board initialised again must not inherit the previous run's time).
  void Reset(std::int64_t t_ns) noexcept { now_ns_ = t_ns; }
  void Advance(std::int64_t dt_ns) noexcept {
    if (dt_ns > 0) now_ns_ += dt_ns;
  }

 private:
  std::int64_t now_ns_;
};

}  // namespace swba::drivers
