// The Linux board's configuration: its config keys, how they reach the rig
// (LinuxRigConfigFor), and what Init refuses before any device is touched. The devices
// themselves run under make test-kernel (tests/test_hal_contract_rig.cpp, tests/test_v4l2.cpp).
#include <catch2/catch.hpp>

#include <cerrno>
#include <cstdio>
#include <memory>
#include <string>

#include "drivers/linux/stream_timing.hpp"
#include "drivers/linux/v4l2_controls.hpp"
#include "drivers/linux/v4l2_device.hpp"
#include "drivers/sync/pair_sync.hpp"
#include "firmware_like/app/app.hpp"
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
  const char* const names[] = {"GREY", "Y10",    "Y16",    "YUYV",   "Y10P",  "Y12",
                               "Y16_BE", "SRGGB8", "SBGGR8", "SGRBG8", "SGBRG8"};
  static_assert(sizeof(names) / sizeof(names[0]) == sizeof(hal::kPixelFormats) / sizeof(hal::kPixelFormats[0]),
                "one spelling per format");
  for (int i = 0; i < 11; ++i) {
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
  CHECK(p.error.find("GREY, Y10, Y16, YUYV, Y10P, Y12, Y16_BE, SRGGB8, SBGGR8, SGRBG8, SGBRG8") != std::string::npos);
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

namespace {

// A linux-board config that gets past the calibration (inline) to the board's own checks.
const char* const kLinuxBase =
    "board: linux\ncamera:\n  width: 640\n  height: 480\n  fps: 20\n"
    "calibration:\n  source: inline\n  left:\n    intrinsics: [400, 400, 320, 240]\n"
    "  right:\n    intrinsics: [400, 400, 320, 240]\n"
    "  T_right_left: [1, 0, 0, -0.1, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n"
    "output:\n  quiet: true\n  directory: test_linux_board_out\n";

constexpr std::int64_t kMs = 1000000;

}  // namespace

TEST_CASE("the pair-sync window is derived from the frame period by default") {
  const Parsed p = ParseText(std::string(kLinuxBase) + "linux:\n  external_trigger: true\n");
  REQUIRE_OK(p.status);
  LinuxBoardSetup s;
  REQUIRE_OK(LinuxBoardSetupFor(p.config, &s));
  // 20 Hz: T = 50 ms; window [0.1 T, 0.9 T], grace 0.8 T, tolerance 0.4 T.
  const drivers::PairSyncConfig& sync = s.rig.camera.sync;
  CHECK(sync.mode == hal::TriggerMode::kExternal);
  CHECK(sync.min_latency_ns == 5 * kMs);
  CHECK(sync.max_latency_ns == 45 * kMs);
  CHECK(sync.max_latency_ns - sync.min_latency_ns < 50 * kMs);
  CHECK(sync.grace_ns == 40 * kMs);
  CHECK(sync.tolerance_ns == 20 * kMs);
  CHECK(s.rig.pulse_width_ns == 1 * kMs);
  CHECK(s.rig.camera.buffers_per_side == 6);
  CHECK(s.rig.camera.trigger_control_external == 1);
  CHECK(s.rig.camera.trigger_control_free_running == 0);
  // 100 Hz: the window follows the period.
  Parsed fast = ParseText(std::string(kLinuxBase) + "linux:\n  external_trigger: true\n");
  fast.config.fps = 100.0;
  REQUIRE_OK(LinuxBoardSetupFor(fast.config, &s));
  CHECK(s.rig.camera.sync.min_latency_ns == 1 * kMs);
  CHECK(s.rig.camera.sync.max_latency_ns == 9 * kMs);
}

TEST_CASE("the sync, trigger and buffer keys reach the rig") {
  const Parsed p = ParseText(std::string(kLinuxBase) +
                             "linux:\n  sync_window_min_ms: 2\n  sync_window_max_ms: 30.5\n  sync_grace_ms: 10\n"
                             "  sync_tolerance_ms: 5\n  trigger_pulse_width_us: 200\n  trigger_control_external: 3\n"
                             "  trigger_control_free_running: -4\n  buffers_per_side: 8\n  stamp_offset_us: 2500.5\n");
  REQUIRE_OK(p.status);
  LinuxBoardSetup s;
  REQUIRE_OK(LinuxBoardSetupFor(p.config, &s));
  CHECK(s.rig.camera.sync.min_latency_ns == 2 * kMs);
  CHECK(s.rig.camera.sync.max_latency_ns == 30500000);
  CHECK(s.rig.camera.sync.grace_ns == 10 * kMs);
  CHECK(s.rig.camera.sync.tolerance_ns == 5 * kMs);
  CHECK(s.rig.pulse_width_ns == 200000);
  CHECK(s.rig.camera.trigger_control_external == 3);
  CHECK(s.rig.camera.trigger_control_free_running == -4);
  CHECK(s.rig.camera.buffers_per_side == 8);
  CHECK(s.rig.camera.trigger_stamp_offset_ns == 2500500);
  const Parsed big = ParseText("linux:\n  buffers_per_side: 16\n");
  CHECK(Key(big.status) == "linux.buffers_per_side");
}

TEST_CASE("linux.exposure and linux.gain: auto, a value, or left as the device has it") {
  using swba::drivers::ControlSetting;
  const Parsed p = ParseText(std::string(kLinuxBase) +
                             "linux:\n  exposure: auto\n  gain: 120\n  left_control_device: /dev/v4l-subdev2\n");
  REQUIRE_OK(p.status);
  LinuxBoardSetup s;
  REQUIRE_OK(LinuxBoardSetupFor(p.config, &s));
  CHECK(s.rig.camera.exposure.mode == ControlSetting::Mode::kAuto);
  CHECK(s.rig.camera.gain.mode == ControlSetting::Mode::kManual);
  CHECK(s.rig.camera.gain.value == 120);
  CHECK(std::string(s.rig.camera.left_control_path) == "/dev/v4l-subdev2");
  CHECK(std::string(s.rig.camera.right_control_path).empty());
  const Parsed d = ParseText(std::string(kLinuxBase));
  REQUIRE_OK(d.status);
  CHECK(d.config.linux_board.exposure.mode == ControlSetting::Mode::kKeep);
  CHECK(d.config.linux_board.gain.mode == ControlSetting::Mode::kKeep);
  struct Case {
    const char* keys;
    const char* key;
  };
  for (const Case& c : {Case{"  exposure: fast\n", "linux.exposure"}, Case{"  gain: 1.5\n", "linux.gain"},
                        Case{"  gain: [1, 2]\n", "linux.gain"}, Case{"  exposure: 3e9\n", "linux.exposure"}}) {
    INFO(c.keys);
    const Parsed bad = ParseText(std::string(kLinuxBase) + "linux:\n" + c.keys);
    CHECK_FALSE(bad.status.ok());
    CHECK(Key(bad.status) == c.key);
    CHECK(bad.error.find(c.key) != std::string::npos);
  }
}

// Init hands the rig's Configure refusal through LinuxDeviceRefusalToKey: the driver's
// exposure and gain refusals (from the real planners, on a node that offers no such control
// or a narrower range) and its control-device open errors come out under the linux.* key.
TEST_CASE("a device's exposure, gain or control-node refusal names the linux key at Init") {
  using swba::drivers::ControlPlan;
  using swba::drivers::ControlRange;
  using swba::drivers::ControlSetting;
  ControlSetting fixed;
  fixed.mode = ControlSetting::Mode::kManual;
  fixed.value = 1000;
  auto none = [](void*, std::uint32_t, ControlRange*) noexcept { return false; };
  auto narrow = [](void*, std::uint32_t, ControlRange* r) noexcept {
    r->minimum = 0;
    r->maximum = 255;
    return true;
  };
  ControlPlan plan;
  const Status no_exposure = drivers::PlanExposure(fixed, none, nullptr, &plan);
  const Status gain_range = drivers::PlanGain(fixed, narrow, nullptr, &plan);
  REQUIRE_FALSE(no_exposure.ok());
  REQUIRE_FALSE(gain_range.ok());
  struct Case {
    Status refused;
    const char* key;
  };
  for (const Case& c : {Case{no_exposure, "linux.exposure"}, Case{gain_range, "linux.gain"},
                        Case{drivers::ErrnoStatus(ENOENT, "open").WithKey("left_control_path"), "linux.left_control_device"},
                        Case{drivers::ErrnoStatus(EACCES, "open").WithKey("right_control_path"), "linux.right_control_device"}}) {
    const Status named = LinuxDeviceRefusalToKey(c.refused);
    INFO(c.refused.ToText().c_str);
    CHECK(named.code() == c.refused.code());
    CHECK(Key(named) == c.key);
    CHECK(std::string(named.message()) == c.refused.message());
  }
  // Anything else passes through as the driver said it, and success stays success.
  const Status busy = drivers::ErrnoStatus(EBUSY, "VIDIOC_S_FMT").WithKey("format");
  CHECK(Key(LinuxDeviceRefusalToKey(busy)) == "format");
  CHECK(LinuxDeviceRefusalToKey(Status::Ok()).ok());
}

TEST_CASE("a sync window or pulse that does not fit the frame period is refused at Init, naming the key") {
  struct Case {
    const char* keys;
    const char* key;
    const char* says;
  };
  const Case cases[] = {
      {"  sync_window_min_ms: 0\n  sync_window_max_ms: 50\n", "linux.sync_window_max_ms", "narrower than the frame period"},
      {"  sync_window_min_ms: 30\n  sync_window_max_ms: 20\n", "linux.sync_window_max_ms", "inverted"},
      {"  sync_window_max_ms: 60\n", "linux.sync_window_max_ms", "narrower than the frame period"},
      {"  external_trigger: false\n  sync_tolerance_ms: 25\n", "linux.sync_tolerance_ms", "below half the frame period"},
      {"  trigger_pulse_width_us: 50000\n", "linux.trigger_pulse_width_us", "shorter than the frame period"},
      {"  stamp_offset_us: 50000\n", "linux.stamp_offset_us", "shorter than the frame period"},
  };
  for (const Case& c : cases) {
    INFO(c.keys);
    const Parsed p = ParseText(std::string(kLinuxBase) + "linux:\n" + c.keys);
    REQUIRE_OK(p.status);
    LinuxBoardSetup s;
    const Status st = LinuxBoardSetupFor(p.config, &s);
    CHECK_FALSE(st.ok());
    CHECK(Key(st) == c.key);
    CHECK(std::string(st.message()).find(c.says) != std::string::npos);
    // App::Init refuses the same before it touches a device (there are none on the host).
    App app;
    ConfigError err;
    const Status init = app.Init(p.config, &err);
    CHECK(Key(init) == c.key);
    INFO(err.text);
    CHECK(std::string(err.text).find(c.key) != std::string::npos);
  }
  // The same window fits at 10 Hz (T = 100 ms).
  Parsed slow = ParseText(std::string(kLinuxBase) + "linux:\n  sync_window_min_ms: 0\n  sync_window_max_ms: 50\n");
  slow.config.fps = 10.0;
  LinuxBoardSetup s;
  REQUIRE_OK(LinuxBoardSetupFor(slow.config, &s));
}

TEST_CASE("a calibration of another image size than camera.width/height is refused at Init") {
  // config/camchain-example.yaml is calibrated at 752x480.
  const std::string camchain = std::string(SWBA_SOURCE_DIR) + "/config/camchain-example.yaml";
  const std::string devices = "linux:\n  left_device: /nonexistent/video0\n  trigger_chip: /nonexistent/gpiochip0\n";
  const Parsed p = ParseText("board: linux\ncamera:\n  width: 640\n  height: 480\n"
                             "calibration:\n  source: kalibr\n  file: " + camchain + "\n" + devices +
                             "output:\n  quiet: true\n  directory: test_linux_board_out\n");
  REQUIRE_OK(p.status);
  App app;
  ConfigError err;
  const Status st = app.Init(p.config, &err);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(Key(st) == "calibration.file");
  INFO(err.text);
  CHECK(std::string(err.text).find("calibration image size differs from camera.width x camera.height") !=
        std::string::npos);
  // At 752x480 the calibration passes and Init goes on to the devices (absent on the host:
  // whatever it says then, it is not the calibration).
  Parsed ok = ParseText("board: linux\ncamera:\n  width: 752\n  height: 480\n"
                        "calibration:\n  source: kalibr\n  file: " + camchain + "\n" + devices +
                        "output:\n  quiet: true\n  directory: test_linux_board_out\n");
  REQUIRE_OK(ok.status);
  App app2;
  const Status st2 = app2.Init(ok.config, nullptr);
  CHECK_FALSE(st2.ok());
  CHECK(Key(st2) != "calibration.file");
}

// swba_fw --probe --measure: the settings proposed from a stream's measured timing parse
// as config keys, and the pair sync built from them pairs that stream.
namespace {

using drivers::StreamTimingSamples;


// 60 frames per side at 20 Hz; stamps `latency` (2 ms more every 10th frame, 2 ms less every
// 10th, 4 frames later) after pulse k (the right side 1 ms later), or,
// free-running, the right side `latency` after the left; dequeued `delivery` after the stamp.
StreamTimingSamples Stream(bool triggered, double latency_ms, double delivery_ms) {
  StreamTimingSamples s;
  s.fps = 20.0;
  s.external_trigger = triggered;
  const std::int64_t T = 50 * kMs, t0 = 1000 * kMs;
  for (int k = 0; k < 60; ++k) {
    const std::int64_t wobble = (k % 10 == 3 ? 2 : k % 10 == 7 ? -2 : 0) * kMs;
    const std::int64_t lat = static_cast<std::int64_t>(latency_ms * 1e6) + wobble;
    s.stamp_ns[0][k] = t0 + k * T + (triggered ? lat : 0);
    s.stamp_ns[1][k] = t0 + k * T + lat + (triggered ? kMs : 0);
    for (int side = 0; side < 2; ++side) {
      s.dequeue_ns[side][k] = s.stamp_ns[side][k] + static_cast<std::int64_t>(delivery_ms * 1e6);
    }
    if (triggered) s.pulse_ns[s.pulses++] = t0 + k * T;
  }
  s.frames[0] = s.frames[1] = 60;
  return s;
}

// The proposal as swba_fw prints it, reduced to its YAML block.
std::string ProposedYaml(const StreamTimingSamples& s, const drivers::StreamProposal& p) {
  drivers::StreamTimingRequest q;
  q.left_device = "/dev/video0";
  q.right_device = "/dev/video1";
  q.width = 640;
  q.height = 480;
  q.fps = s.fps;
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  drivers::PrintStreamTiming(drivers::SummariseStreamTiming(s), p, q, f);
  std::rewind(f);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) text += buf;
  std::fclose(f);
  const std::string head = "proposed configuration (YAML):\n";
  const std::size_t at = text.find(head);
  REQUIRE(at != std::string::npos);
  return "board: linux\n" + text.substr(at + head.size());
}

void NoRelease(void*, drivers::Side, std::uint32_t) noexcept {}

// Pairs the stream with the sync the config gives: how many pairs come out.
std::uint64_t PairsWith(const AppConfig& c, const StreamTimingSamples& s) {
  LinuxBoardSetup setup;
  REQUIRE_OK(LinuxBoardSetupFor(c, &setup));
  drivers::PairSync sync;
  REQUIRE_OK(sync.Configure(setup.rig.camera.sync, &NoRelease, nullptr));
  drivers::SyncedPair pair;
  for (int k = 0; k < s.frames[0]; ++k) {
    if (s.external_trigger) sync.PushPulse(hal::TriggerPulse{static_cast<std::uint64_t>(k), s.pulse_ns[k]});
    for (int side = 0; side < 2; ++side) {
      drivers::SyncImage im;
      im.sequence = static_cast<std::uint64_t>(k);
      im.timestamp_ns = s.stamp_ns[side][k];
      im.buffer = static_cast<std::uint32_t>(2 * k + side);
      sync.PushImage(side == 0 ? drivers::Side::kLeft : drivers::Side::kRight, im);
    }
    sync.Advance(s.dequeue_ns[1][k]);
    while (sync.PopPair(&pair)) {
    }
  }
  return sync.Counters().pairs;
}

}  // namespace

TEST_CASE("probe --measure: a trigger latency beyond the derived window gets a window that pairs it") {
  // Frames stamped 46 +- 2 ms (right 1 ms later) after their pulse: past 0.9 T = 45 ms.
  const StreamTimingSamples s = Stream(true, 46.0, 3.0);
  const drivers::StreamTimingSummary sum = drivers::SummariseStreamTiming(s);
  CHECK(sum.period[0].median == Approx(50.0));
  CHECK(sum.jitter_ms[0] == Approx(2.0));
  CHECK(sum.latency[0].min == Approx(44.0));
  CHECK(sum.latency[1].max == Approx(49.0));
  CHECK(sum.delivery[0].max == Approx(3.0));
  const drivers::StreamProposal p = drivers::ProposeStreamSettings(sum);
  REQUIRE(p.window_ok);
  CHECK(p.sync_window_min_ms == Approx(42.75));  // 44 - max(1, 5 / 4)
  CHECK(p.sync_window_max_ms == Approx(50.25));
  CHECK(p.sync_grace_ms == Approx(40.0));       // 0.8 T: above the delivery latency + 1 ms
  const Parsed proposed = ParseText(ProposedYaml(s, p));
  INFO(proposed.error);
  REQUIRE_OK(proposed.status);
  CHECK(PairsWith(proposed.config, s) >= 59);
  const Parsed derived = ParseText("board: linux\n");
  REQUIRE_OK(derived.status);
  CHECK(PairsWith(derived.config, s) <= 6);  // the derived [5, 45] ms window: only the early ones
  // Stamps in another clock than the pulses' do not give a window.
  StreamTimingSamples other = s;
  other.monotonic[1] = false;
  const drivers::StreamProposal q = drivers::ProposeStreamSettings(drivers::SummariseStreamTiming(other));
  CHECK_FALSE(q.window_ok);
  REQUIRE(q.refused != nullptr);
  CHECK(std::string(q.refused).find("CLOCK_MONOTONIC") != std::string::npos);
}

TEST_CASE("probe --measure: free-running skew sets the tolerance, unlocked nodes get none") {
  const StreamTimingSamples locked = Stream(false, 6.0, 2.0);  // right 4..8 ms after left
  const drivers::StreamProposal p = drivers::ProposeStreamSettings(drivers::SummariseStreamTiming(locked));
  REQUIRE(p.tolerance_ok);
  CHECK(p.sync_tolerance_ms == Approx(13.0));  // 1.5 x 8 + 1
  const Parsed proposed = ParseText(ProposedYaml(locked, p));
  INFO(proposed.error);
  REQUIRE_OK(proposed.status);
  CHECK(proposed.config.linux_board.sync_tolerance_ms == Approx(13.0));
  CHECK(PairsWith(proposed.config, locked) >= 59);

  const StreamTimingSamples unlocked = Stream(false, 16.0, 2.0);  // up to 18 ms apart at 20 Hz
  const drivers::StreamProposal q = drivers::ProposeStreamSettings(drivers::SummariseStreamTiming(unlocked));
  CHECK_FALSE(q.tolerance_ok);
  REQUIRE(q.refused != nullptr);
  CHECK(std::string(q.refused).find("not locked") != std::string::npos);
  const Parsed block = ParseText(ProposedYaml(unlocked, q));
  REQUIRE_OK(block.status);
  CHECK(block.config.linux_board.sync_tolerance_ms < 0.0);  // not written: derived
}

TEST_CASE("probe --measure: a slow driver's delivery latency widens the grace") {
  const drivers::StreamProposal p =
      drivers::ProposeStreamSettings(drivers::SummariseStreamTiming(Stream(true, 12.0, 45.0)));
  CHECK(p.sync_grace_ms == Approx(46.0));
}

TEST_CASE("probe --measure: a bad request is refused before any device is opened") {
  drivers::StreamTimingSamples s;
  drivers::StreamTimingRequest q;
  CHECK(drivers::MeasureStreamTiming(q, &s).code() == StatusCode::kInvalidArgument);
  q.left_device = "/nonexistent/a";
  q.right_device = "/nonexistent/b";
  q.frames = 3;
  CHECK(Key(drivers::MeasureStreamTiming(q, &s)) == "frames");
  q.frames = 40;
  q.fps = 0.0;
  CHECK(Key(drivers::MeasureStreamTiming(q, &s)) == "fps");
  q.fps = 20.0;
  const Status st = drivers::MeasureStreamTiming(q, &s);
  CHECK(st.code() == StatusCode::kNotFound);
  CHECK(Key(st) == "left_device");
}
