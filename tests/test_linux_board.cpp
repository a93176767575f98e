// The Linux board's configuration: its config keys, how they reach the rig
// (LinuxRigConfigFor), and what Init refuses before any device is touched. The devices
// themselves run under make test-kernel (tests/test_hal_contract_rig.cpp, tests/test_v4l2.cpp).
#include <catch2/catch.hpp>

#include <memory>
#include <string>

#include "drivers/linux/v4l2_device.hpp"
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
