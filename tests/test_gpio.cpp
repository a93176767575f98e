// libgpiod trigger and input: clean failures without a chip, config validation.
// (The real lines are exercised by the contract suite under make test-kernel.)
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
