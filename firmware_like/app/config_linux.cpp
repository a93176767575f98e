// The linux.* keys of the config (docs/configuration.md, "linux"): devices, trigger, sync,
// pixel format, exposure and gain, stamps.
#include <array>

#include "drivers/linux/v4l2_device.hpp"
#include "drivers/support/frame_pool.hpp"
#include "firmware_like/app/config_reader.hpp"

namespace swba::app::config_detail {

void ReadLinuxKeys(Reader& r, LinuxBoardConfig* out) {
  constexpr double kMaxU32 = 4294967295.0;
  LinuxBoardConfig& b = *out;
  r.Text("linux.left_device", b.left_device, sizeof(Path));
  r.Text("linux.right_device", b.right_device, sizeof(Path));
  r.Text("linux.trigger_chip", b.trigger_chip, sizeof(Path));
  r.Integer("linux.trigger_line", 0, 4095, &b.trigger_line);
  r.Bool("linux.external_trigger", &b.external_trigger);
  r.Integer("linux.v4l2_buffers", drivers::V4l2Device::kMinBuffers, drivers::V4l2Device::kMaxBuffers, &b.v4l2_buffers);
  r.Integer("linux.trigger_control_id", 0, kMaxU32, &b.trigger_control_id);
  r.Integer("linux.trigger_priority", 0, 99, &b.trigger_priority);
  // The names of hal::PixelFormatName, in enum order (Choice stores the index).
  static const auto kPixelFormatNames = [] {
    constexpr std::size_t n = sizeof(hal::kPixelFormats) / sizeof(hal::kPixelFormats[0]);
    std::array<const char*, n + 1> names{};
    for (std::size_t i = 0; i < n; ++i) names[i] = hal::PixelFormatName(hal::kPixelFormats[i]);
    return names;
  }();
  r.Choice("linux.pixel_format", kPixelFormatNames.data(), &b.pixel_format);
  r.Integer("linux.buffers_per_side", 2, drivers::FramePool::kMaxSlotsPerSide, &b.buffers_per_side);
  r.Integer("linux.trigger_control_external", -2147483648.0, 2147483647.0, &b.trigger_control_external);
  r.Integer("linux.trigger_control_free_running", -2147483648.0, 2147483647.0, &b.trigger_control_free_running);
  r.Number("linux.trigger_pulse_width_us", 1.0, 1e6, &b.trigger_pulse_width_us);
  r.Number("linux.stamp_offset_us", 0.0, 1e6, &b.stamp_offset_us);
  r.Control("linux.exposure", -2147483648.0, 2147483647.0, &b.exposure);
  r.Control("linux.gain", -2147483648.0, 2147483647.0, &b.gain);
  r.Text("linux.left_control_device", b.left_control_device, sizeof(Path));
  r.Text("linux.right_control_device", b.right_control_device, sizeof(Path));
  r.Number("linux.sync_window_min_ms", 0.0, 1000.0, &b.sync_window_min_ms);
  r.Number("linux.sync_window_max_ms", 0.0, 1000.0, &b.sync_window_max_ms);
  r.Number("linux.sync_grace_ms", 0.0, 10000.0, &b.sync_grace_ms);
  r.Number("linux.sync_tolerance_ms", 0.001, 1000.0, &b.sync_tolerance_ms);

}

}  // namespace swba::app::config_detail
