// SimTrigger: a trigger line in virtual time.
//
// Pulses are due every 1/rate from Start; the simulated camera issues each one when its
// clock reaches it (Issue) and the record goes into the same lock-free SPSC ring the real
// trigger thread uses, so the consumer side is identical.
#pragma once

#include <cstdint>

#include "common/ring_buffer.hpp"
#include "drivers/sim/sim_clock.hpp"
#include "hal/trigger_output.hpp"

namespace swba::drivers {

class SimTrigger final : public hal::TriggerOutput {
 public:
  static constexpr std::size_t kRecordCapacity = 64;

  explicit SimTrigger(SimClock* clock) noexcept : clock_(clock) {}

  Status Configure(const hal::TriggerConfig& config) noexcept override {
    if (!(config.rate_hz > 0.0) || config.rate_hz > 1000.0) {
      return Status(StatusCode::kInvalidArgument, "trigger rate must be in (0, 1000] Hz", "rate_hz");
    }
    const double period = 1e9 / config.rate_hz;
    if (config.pulse_width_ns <= 0 || static_cast<double>(config.pulse_width_ns) >= period) {
      return Status(StatusCode::kInvalidArgument, "pulse width must be in (0, period)", "pulse_width_ns");
    }
    if (running_) return Status(StatusCode::kFailedPrecondition, "configure while running");
    config_ = config;
    period_ns_ = static_cast<std::int64_t>(period);
    configured_ = true;
    return Status::Ok();
  }
  Status Start() noexcept override {
    if (!configured_) return Status(StatusCode::kFailedPrecondition, "trigger not configured");
    if (running_) return Status(StatusCode::kFailedPrecondition, "trigger already running");
    running_ = true;
    next_ns_ = clock_->NowNs() + period_ns_;
    next_sequence_ = 0;
    return Status::Ok();
  }
  Status Stop() noexcept override {
    if (!running_) return Status(StatusCode::kFailedPrecondition, "trigger not running");
    running_ = false;
    return Status::Ok();
  }
  bool PopPulse(hal::TriggerPulse* out) noexcept override { return records_.TryPop(out); }
  hal::TriggerStats Stats() const noexcept override { return stats_; }

  bool running() const noexcept { return running_; }
  std::int64_t NextPulseNs() const noexcept { return next_ns_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  // Issues the due pulse. record=false models a record lost on the way (counted as overrun).
  hal::TriggerPulse Issue(bool record = true) noexcept {
    hal::TriggerPulse p{next_sequence_++, next_ns_};
    next_ns_ += period_ns_;
    ++stats_.pulses_issued;
    if (!record || !records_.TryPush(p)) ++stats_.records_overrun;
    return p;
  }

 private:
  SimClock* clock_;
  hal::TriggerConfig config_;
  bool configured_ = false;
  bool running_ = false;
  std::int64_t period_ns_ = 50000000;
  std::int64_t next_ns_ = 0;
  std::uint64_t next_sequence_ = 0;
  hal::TriggerStats stats_{0, 0, 0, 0, true};
  SpscRing<hal::TriggerPulse, kRecordCapacity> records_;
};

}  // namespace swba::drivers
