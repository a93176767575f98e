// SimGpioInput: a simulated strobe (exposure-out) line in virtual time.
//
// Rising edge every period from Start, falling edge pulse_width later; WaitEdge moves the
// virtual clock to the next edge, or to the deadline (kTimeout). Seeded missed edges model
// a noisy line.
#pragma once

#include <cstdint>

#include "drivers/sim/sim_clock.hpp"
#include "hal/gpio_input.hpp"

namespace swba::drivers {

class SimGpioInput final : public hal::GpioInput {
 public:
  SimGpioInput(SimClock* clock, std::int64_t period_ns, std::int64_t pulse_width_ns,
               double miss_probability = 0.0, std::uint64_t seed = 1) noexcept
      : clock_(clock), period_ns_(period_ns), width_ns_(pulse_width_ns), miss_(miss_probability),
        state_(seed * 0x9e3779b97f4a7c15ull + 1) {
    next_rise_ns_ = clock_->NowNs() + period_ns_;
  }

  Status WaitEdge(std::int64_t timeout_ns, hal::GpioEdgeEvent* out) noexcept override {
    if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null event");
    if (period_ns_ <= 0 || width_ns_ <= 0 || width_ns_ >= period_ns_) {
      return Status(StatusCode::kInvalidArgument, "strobe period/width invalid");
    }
    const std::int64_t deadline = clock_->NowNs() + (timeout_ns < 0 ? 0 : timeout_ns);
    for (;;) {
      const bool rising = !high_;
      const std::int64_t t = rising ? next_rise_ns_ : next_rise_ns_ - period_ns_ + width_ns_;
      if (t > deadline) {
        clock_->Set(deadline);
        ++stats_.timeouts;
        return Status(StatusCode::kTimeout, "no edge within the timeout");
      }
      clock_->Set(t);
      high_ = rising;
      if (rising) next_rise_ns_ += period_ns_;
      if (rising && Roll() < miss_) {
        high_ = false;  // the whole pulse is lost
        continue;
      }
      out->edge = rising ? hal::Edge::kRising : hal::Edge::kFalling;
      out->time_ns = t;
      out->sequence = stats_.events++;
      return Status::Ok();
    }
  }
  hal::GpioInputStats Stats() const noexcept override { return stats_; }

 private:
  double Roll() noexcept {
    state_ ^= state_ >> 12;
    state_ ^= state_ << 25;
    state_ ^= state_ >> 27;
    return static_cast<double>((state_ * 0x2545f4914f6cdd1dull) >> 11) * (1.0 / 9007199254740992.0);
  }
  SimClock* clock_;
  std::int64_t period_ns_;
  std::int64_t width_ns_;
  double miss_;
  std::uint64_t state_;
  std::int64_t next_rise_ns_ = 0;
  bool high_ = false;
  hal::GpioInputStats stats_;
};

}  // namespace swba::drivers
