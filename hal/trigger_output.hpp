// hal::TriggerOutput: the line that starts both exposures.
//
// Every pulse gets a sequence number and the time it was issued; the consumer (pair sync)
// drains them with PopPulse. The producer never waits for the consumer: when the pulse
// record queue is full the pulse still goes out and the record is counted as overrun.
#pragma once

#include <cstdint>

#include "common/status.hpp"

namespace swba::hal {

struct TriggerConfig {
  double rate_hz = 20.0;                // pulses per second [Hz]
  std::int64_t pulse_width_ns = 1000000;  // high time of one pulse [ns]
};

struct TriggerPulse {
  std::uint64_t sequence = 0;  // 0, 1, 2, ... since Start; a gap is a missed pulse
  std::int64_t time_ns = 0;    // when the rising edge was issued, CLOCK_MONOTONIC [ns]
};

struct TriggerStats {
  std::uint64_t pulses_issued = 0;     // rising edges that went out (each has a record)
  std::uint64_t records_overrun = 0;   // pulse issued but its record did not fit the queue
  std::uint64_t deadlines_missed = 0;  // the pulse could not be issued on time and was skipped
  std::uint64_t line_errors = 0;       // writes to the line that failed; a failed rising edge is no
                                       // pulse: no record, its sequence number is skipped
  bool realtime_scheduling = false;    // SCHED_FIFO granted (real drivers); true in sim
};

class TriggerOutput {
 public:
  virtual ~TriggerOutput() = default;
  virtual Status Configure(const TriggerConfig& config) noexcept = 0;
  virtual Status Start() noexcept = 0;
  virtual Status Stop() noexcept = 0;
  // Oldest unread pulse record; false when none is pending.
  virtual bool PopPulse(TriggerPulse* out) noexcept = 0;
  virtual TriggerStats Stats() const noexcept = 0;
};

}  // namespace swba::hal
