// libgpiod trigger and input: clean failures without a chip, config validation.
// (The real lines are exercised by the contract suite under make test-kernel.) The trigger
// thread itself runs here on an injected line writer (also under make tsan).
#include <time.h>

#include <atomic>
#include <vector>

#include "drivers/linux/gpiod_input.hpp"
#include "drivers/linux/gpiod_trigger.hpp"
#include "test_support.hpp"

using namespace swba::drivers;
using swba::StatusCode;

TEST_CASE("gpio: a missing chip is reported, not fatal") {
  GpiodTriggerConfig c;
  c.chip_path = "/nonexistent/gpiochip9";
  GpiodTrigger trigger(c);
  CHECK(trigger.Open().code() == StatusCode::kNotFound);
  GpiodInputConfig ic;
  ic.chip_path = "/nonexistent/gpiochip9";
  GpiodInput input(ic);
  CHECK(input.Open().code() == StatusCode::kNotFound);
  swba::hal::GpioEdgeEvent e;
  CHECK(input.WaitEdge(0, &e).code() == StatusCode::kFailedPrecondition);
  CHECK(input.WaitEdge(0, nullptr).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("gpio: trigger configuration is validated before any line is touched") {
  GpiodTrigger trigger(GpiodTriggerConfig{});
  swba::hal::TriggerConfig t;
  t.rate_hz = -1.0;
  CHECK(trigger.Configure(t).code() == StatusCode::kInvalidArgument);
  t.rate_hz = 20.0;
  t.pulse_width_ns = 0;
  CHECK(trigger.Configure(t).code() == StatusCode::kInvalidArgument);
  t.pulse_width_ns = 1000000;
  REQUIRE_OK(trigger.Configure(t));
  CHECK(trigger.Start().code() == StatusCode::kFailedPrecondition);  // no line open
  CHECK(trigger.Stop().code() == StatusCode::kFailedPrecondition);
  swba::hal::TriggerPulse p;
  CHECK_FALSE(trigger.PopPulse(&p));
}

namespace {

// A line whose every third rising-edge write fails (the falling edges always work).
struct FlakyLine {
  std::atomic<int> rising{0};
  std::atomic<int> failed{0};
  static int Write(void* context, int value) noexcept {
    auto* self = static_cast<FlakyLine*>(context);
    if (value == 0) return 0;
    if (self->rising.fetch_add(1) % 3 == 2) {
      self->failed.fetch_add(1);
      return -1;
    }
    return 0;
  }
};

}  // namespace

TEST_CASE("gpio: a failed write of the rising edge is counted, and is no pulse") {
  FlakyLine line;
  GpiodTriggerConfig c;
  c.line_writer = &FlakyLine::Write;
  c.line_writer_context = &line;
  GpiodTrigger trigger(c);
  swba::hal::TriggerConfig t;
  t.rate_hz = 200.0;
  t.pulse_width_ns = 500000;
  REQUIRE_OK(trigger.Configure(t));
  REQUIRE_OK(trigger.Start());
  const timespec wait{0, 150000000};
  nanosleep(&wait, nullptr);
  REQUIRE_OK(trigger.Stop());
  std::vector<swba::hal::TriggerPulse> pulses;
  swba::hal::TriggerPulse p;
  while (trigger.PopPulse(&p)) pulses.push_back(p);
  const auto s = trigger.Stats();
  const int failed = line.failed.load();
  REQUIRE(failed >= 2);
  CHECK(s.line_errors == static_cast<std::uint64_t>(failed));
  // Only the edges that went out are pulses, each with its record.
  CHECK(s.pulses_issued == static_cast<std::uint64_t>(line.rising.load() - failed));
  CHECK(pulses.size() == s.pulses_issued - s.records_overrun);
  // The failed edges' sequence numbers are skipped: the pair sync sees them as gaps.
  REQUIRE_FALSE(pulses.empty());
  for (std::size_t i = 1; i < pulses.size(); ++i) CHECK(pulses[i].sequence > pulses[i - 1].sequence);
  const std::uint64_t missing = pulses.back().sequence + 1 - pulses.size();
  CHECK(missing + 1 >= static_cast<std::uint64_t>(failed));  // the last failure may follow the last record
  CHECK(missing <= static_cast<std::uint64_t>(failed) + s.deadlines_missed);
}
