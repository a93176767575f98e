// hal::GpioInput: edge events of an input line, e.g. a camera's strobe / exposure-out pin.
#pragma once

#include <cstdint>

#include "common/status.hpp"

namespace swba::hal {

enum class Edge : std::uint8_t { kRising, kFalling };

struct GpioEdgeEvent {
  Edge edge = Edge::kRising;
  std::int64_t time_ns = 0;    // kernel timestamp, CLOCK_MONOTONIC [ns]
  std::uint64_t sequence = 0;  // events read since the line was opened
};

struct GpioInputStats {
  std::uint64_t events = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t read_errors = 0;
};

class GpioInput {
 public:
  virtual ~GpioInput() = default;
  // Waits up to timeout_ns [ns] for one edge. kTimeout when nothing came.
  virtual Status WaitEdge(std::int64_t timeout_ns, GpioEdgeEvent* out) noexcept = 0;
  virtual GpioInputStats Stats() const noexcept = 0;
};

}  // namespace swba::hal
