// WallPacer: holds a virtual-time board to the wall clock (loop.realtime).
//
// The sim and replay boards stamp frames in a virtual clock that the loop moves (event by
// event, plus the processing time it charges), so by default they run as fast as the host
// computes. Paced, the board waits before it hands out a frame until as much wall time has
// passed since the first one as virtual time has: the frame rate a user of the board sees,
// and with it the real spacing of the work the correction thread gets. A frame whose time
// has already passed (the loop is behind) is handed out at once.
#pragma once

#include <time.h>

#include <cstdint>

#include "drivers/linux/monotonic_clock.hpp"

namespace swba::app {

class WallPacer {
 public:
  // The next PaceTo starts the pacing over (a new recording, a new run).
  void Restart() noexcept { first_ns_ = -1; }
  // Sleeps until wall_start + (virtual_ns - first virtual_ns).
  void PaceTo(std::int64_t virtual_ns) noexcept {
    const std::int64_t now = drivers::MonotonicClock().NowNs();
    if (first_ns_ < 0) {
      first_ns_ = virtual_ns;
      wall_start_ns_ = now;
      return;
    }
    const std::int64_t wait = wall_start_ns_ + (virtual_ns - first_ns_) - now;
    if (wait <= 0) return;
    timespec ts{static_cast<time_t>(wait / 1000000000LL), static_cast<long>(wait % 1000000000LL)};
    nanosleep(&ts, nullptr);
  }

 private:
  std::int64_t first_ns_ = -1;
  std::int64_t wall_start_ns_ = 0;
};

}  // namespace swba::app
