// hal::Clock: monotonic time for timestamps and deadlines.
#pragma once

#include <cstdint>

namespace swba::hal {

class Clock {
 public:
  virtual ~Clock() = default;
  // Monotonic time [ns] since an arbitrary epoch; never goes backwards.
  virtual std::int64_t NowNs() const noexcept = 0;
};

}  // namespace swba::hal
