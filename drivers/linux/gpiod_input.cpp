#include "drivers/linux/gpiod_input.hpp"

#include <errno.h>
#include <gpiod.h>

#include "drivers/linux/v4l2_device.hpp"

namespace swba::drivers {

Status GpiodInput::Open() noexcept {
  Close();
  chip_ = gpiod_chip_open(config_.chip_path);
  if (chip_ == nullptr) return ErrnoStatus(errno, "chip_path");
  line_ = gpiod_chip_get_line(chip_, config_.line_offset);
  if (line_ == nullptr) {
    Close();
    return Status(StatusCode::kNotFound, "no such line on the chip", "line_offset");
  }
  if (gpiod_line_request_both_edges_events(line_, config_.consumer) != 0) {
    const int e = errno;
    Close();
    return ErrnoStatus(e, "gpiod_line_request_both_edges_events");
  }
  return Status::Ok();
}

void GpiodInput::Close() noexcept {
  if (line_ != nullptr) gpiod_line_release(line_);
  line_ = nullptr;
  if (chip_ != nullptr) gpiod_chip_close(chip_);
  chip_ = nullptr;
}

Status GpiodInput::WaitEdge(std::int64_t timeout_ns, hal::GpioEdgeEvent* out) noexcept {
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null event");
  if (line_ == nullptr) return Status(StatusCode::kFailedPrecondition, "line not open");
  if (timeout_ns < 0) timeout_ns = 0;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(timeout_ns % 1000000000LL);
  int r;
  do {
    r = gpiod_line_event_wait(line_, &ts);
  } while (r < 0 && errno == EINTR);
  if (r == 0) {
    ++stats_.timeouts;
    return Status(StatusCode::kTimeout, "no edge within the timeout");
  }
  gpiod_line_event ev{};
  if (r < 0 || gpiod_line_event_read(line_, &ev) != 0) {
    ++stats_.read_errors;
    return ErrnoStatus(errno, "gpiod_line_event_read");
  }
  out->edge = ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE ? hal::Edge::kRising : hal::Edge::kFalling;
  out->time_ns = static_cast<std::int64_t>(ev.ts.tv_sec) * 1000000000LL + ev.ts.tv_nsec;
  out->sequence = stats_.events++;
  return Status::Ok();
}

}  // namespace swba::drivers
