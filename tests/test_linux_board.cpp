// The Linux board's configuration: its config keys, how they reach the rig
// (LinuxRigConfigFor), and what Init refuses before any device is touched. The devices
// themselves run under make test-kernel (tests/test_hal_contract_rig.cpp, tests/test_v4l2.cpp).
#include <catch2/catch.hpp>

#include <memory>
#include <string>

#include "drivers/linux/v4l2_device.hpp"
#include "firmware_like/app/board_linux.hpp"
#include "firmware_like/app/config.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

struct Parsed {
  Status status;  // its key may point into the tree: the tree lives as long as this
  AppConfig config;
  std::string error;
  std::unique_ptr<ConfigTree> tree;
};

Parsed ParseText(const std::string& yaml) {
  Parsed p;
  p.tree = std::make_unique<ConfigTree>();
  ConfigError err;
  p.status = p.tree->LoadFromString(("%YAML:1.0\n" + yaml).c_str());
  if (p.status.ok()) p.status = ParseConfig(*p.tree, &p.config, &err);
  p.error = err.text;
  return p;
}

std::string Key(const Status& s) { return s.key() != nullptr ? s.key() : ""; }

}  // namespace

TEST_CASE("linux.v4l2_buffers takes exactly the range the V4L2 driver maps") {
  using drivers::V4l2Device;
  const Parsed top = ParseText("linux:\n  v4l2_buffers: " + std::to_string(V4l2Device::kMaxBuffers) + "\n");
  REQUIRE_OK(top.status);
  CHECK(top.config.linux_board.v4l2_buffers == V4l2Device::kMaxBuffers);
  const Parsed over = ParseText("linux:\n  v4l2_buffers: " + std::to_string(V4l2Device::kMaxBuffers + 1) + "\n");
  CHECK(over.status.code() == StatusCode::kOutOfRange);
  CHECK(Key(over.status) == "linux.v4l2_buffers");
  INFO(over.error);
  CHECK(over.error.find("[2, 8]") != std::string::npos);
  const Parsed under = ParseText("linux:\n  v4l2_buffers: " + std::to_string(V4l2Device::kMinBuffers - 1) + "\n");
  CHECK(under.status.code() == StatusCode::kOutOfRange);
}

TEST_CASE("linux.pixel_format selects what the cameras are asked for") {
  const char* const names[] = {"GREY", "Y10", "Y16", "YUYV"};
  for (int i = 0; i < 4; ++i) {
    const auto format = static_cast<hal::PixelFormat>(i);
    INFO(names[i]);
    CHECK(std::string(hal::PixelFormatName(format)) == names[i]);
    const Parsed p = ParseText(std::string("board: linux\nlinux:\n  pixel_format: ") + names[i] + "\n");
    REQUIRE_OK(p.status);
    CHECK(p.config.linux_board.pixel_format == format);
    LinuxBoardSetup setup;
    REQUIRE_OK(LinuxBoardSetupFor(p.config, &setup));
    CHECK(setup.camera.format == format);
  }
  const Parsed p = ParseText("linux:\n  pixel_format: RGB3\n");
  CHECK(p.status.code() == StatusCode::kInvalidArgument);
  CHECK(Key(p.status) == "linux.pixel_format");
  INFO(p.error);
  CHECK(p.error.find("GREY, Y10, Y16, YUYV") != std::string::npos);
  // The default stays GREY.
  const Parsed d = ParseText("board: linux\n");
  REQUIRE_OK(d.status);
  CHECK(d.config.linux_board.pixel_format == hal::PixelFormat::kGrey8);
}

TEST_CASE("the linux keys reach the rig") {
  const Parsed p = ParseText(
      "board: linux\ncamera:\n  width: 640\n  height: 360\n  fps: 30\n"
      "linux:\n  left_device: /dev/video4\n  right_device: /dev/video5\n  v4l2_buffers: 3\n"
      "  external_trigger: false\n  trigger_chip: /dev/gpiochip2\n  trigger_line: 7\n  trigger_priority: 50\n"
      "  trigger_control_id: 10094865\n");
  REQUIRE_OK(p.status);
  LinuxBoardSetup s;
  REQUIRE_OK(LinuxBoardSetupFor(p.config, &s));
  CHECK(std::string(s.rig.camera.left_path) == "/dev/video4");
  CHECK(std::string(s.rig.camera.right_path) == "/dev/video5");
  CHECK(s.rig.camera.v4l2_buffers == 3);
  CHECK_FALSE(s.rig.external_trigger);
  CHECK(std::string(s.rig.trigger.chip_path) == "/dev/gpiochip2");
  CHECK(s.rig.trigger.line_offset == 7u);
  CHECK(s.rig.trigger.realtime_priority == 50);
  CHECK(s.rig.camera.trigger_control_id == 10094865u);
  CHECK(s.camera.width == 640);
  CHECK(s.camera.height == 360);
  CHECK(s.camera.fps == Approx(30.0));
  CHECK(s.camera.trigger_mode == hal::TriggerMode::kFreeRunning);
}
