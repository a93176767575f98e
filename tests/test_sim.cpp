// Simulated rig: determinism, rendering, ground truth, and every injected fault counted.
#include <cmath>
#include <cstring>
#include <memory>
#include <vector>

#include "drivers/sim/sim_rig.hpp"
#include "test_support.hpp"

using namespace swba::drivers;
using swba::StatusCode;
using swba::hal::StereoFrame;

namespace {

#if defined(SWBA_TEST_EMULATED)
constexpr int kScale = 1;  // qemu-user is ~20x slower: keep workloads modest
#else
constexpr int kScale = 4;
#endif

// Quarter-size rig (188x120) for tests that need many frames.
SimRigConfig SmallConfig(SimScenario scenario = SimScenario::kCorridorLoop) {
  SimRigConfig c;
  c.scenario = scenario;
  c.calibration.width = 188;
  c.calibration.height = 120;
  c.calibration.fx = c.calibration.fy = 458.0 / 4.0;
  c.calibration.cx = 367.0 / 4.0;
  c.calibration.cy = 248.0 / 4.0;
  return c;
}

swba::hal::CameraConfig CameraFor(const SimRigConfig& c, bool external = true) {
  swba::hal::CameraConfig cc;
  cc.width = c.calibration.width;
  cc.height = c.calibration.height;
  cc.trigger_mode = external ? swba::hal::TriggerMode::kExternal : swba::hal::TriggerMode::kFreeRunning;
  return cc;
}

std::unique_ptr<SimRig> StartedRig(const SimRigConfig& c, bool external = true) {
  auto rig = std::make_unique<SimRig>(c);
  REQUIRE_OK(rig->Open());
  REQUIRE_OK(rig->Configure(CameraFor(c, external)));
  REQUIRE_OK(rig->Start());
  return rig;
}

// Pulls n pairs (releasing each); returns how many arrived. Tolerates device-lost reports.
int Pump(SimRig& rig, int n, std::vector<StereoFrame>* frames = nullptr) {
  int got = 0;
  for (int i = 0; i < n * 3 && got < n; ++i) {
    StereoFrame f;
    const swba::Status s = rig.camera().WaitPair(200000000, &f);
    if (s.code() == StatusCode::kDeviceLost || s.code() == StatusCode::kTimeout) continue;
    REQUIRE_OK(s);
    if (frames != nullptr) frames->push_back(f);
    REQUIRE_OK(rig.camera().Release(f));
    ++got;
  }
  return got;
}

double StdDev(const swba::ImageView& im) {
  double sum = 0, sum2 = 0;
  for (int y = 0; y < im.height; ++y) {
    for (int x = 0; x < im.width; ++x) {
      sum += im.At(x, y);
      sum2 += im.At(x, y) * im.At(x, y);
    }
  }
  const double n = static_cast<double>(im.width) * im.height;
  return std::sqrt(std::fmax(0.0, sum2 / n - (sum / n) * (sum / n)));
}

}  // namespace

TEST_CASE("sim: GIVEN a trigger stamp offset WHEN triggered THEN both images are stamped at mid-exposure") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  // The sensor starts exposing exposure_delay_ns after the edge: + half the exposure = the
  // instant the sim's ground truth is taken at.
  c.trigger_stamp_offset_ns = c.exposure_delay_ns + c.exposure_ns / 2;
  auto rig = StartedRig(c);
  int got = 0;
  for (int i = 0; i < 60 && got < 20; ++i) {
    StereoFrame f;
    const swba::Status s = rig->camera().WaitPair(200000000, &f);
    if (s.code() == StatusCode::kTimeout) continue;
    REQUIRE_OK(s);
    REQUIRE(f.triggered);
    swba::drivers::SimGroundTruth gt;
    REQUIRE_OK(rig->camera().GroundTruth(f, &gt));
    CHECK(f.left_meta.timestamp_ns == f.trigger_time_ns + c.trigger_stamp_offset_ns);
    CHECK(f.left_meta.timestamp_ns == gt.time_ns);
    CHECK(f.right_meta.timestamp_ns == f.left_meta.timestamp_ns);
    CHECK(f.left_meta.marks == swba::hal::TimestampMarks::kMidExposure);
    CHECK(f.right_meta.marks == swba::hal::TimestampMarks::kMidExposure);
    REQUIRE_OK(rig->camera().Release(f));
    ++got;
  }
  CHECK(got == 20);
  // Free-running pairs have no pulse: they keep the sensors' stamps.
  auto free = StartedRig(c, false);
  std::vector<StereoFrame> frames;
  REQUIRE(Pump(*free, 5, &frames) == 5);
  for (const StereoFrame& f : frames) {
    CHECK_FALSE(f.triggered);
    CHECK(f.left_meta.marks == swba::hal::TimestampMarks::kStartOfExposure);
    CHECK(f.right_meta.timestamp_ns - f.left_meta.timestamp_ns == c.right_extra_delay_ns + c.free_running_offset_ns);
  }
}

TEST_CASE("sim: GIVEN the corridor rig WHEN streaming THEN pairs match pulses one to one") {
  SimRigConfig c = SmallConfig();
  auto rig = StartedRig(c);
  std::vector<StereoFrame> frames;
  REQUIRE(Pump(*rig, 100, &frames) == 100);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const StereoFrame& f = frames[i];
    CHECK(f.triggered);
    CHECK(f.trigger_sequence == i);
    CHECK(f.left_meta.sequence == i);
    CHECK(f.right_meta.sequence == i);
    CHECK(f.pair_index == i);
    CHECK(f.left_meta.marks == swba::hal::TimestampMarks::kStartOfExposure);
    CHECK(f.left_meta.timestamp_ns - f.trigger_time_ns == c.exposure_delay_ns);
    CHECK(f.right_meta.timestamp_ns - f.trigger_time_ns == c.exposure_delay_ns + c.right_extra_delay_ns);
    if (i > 0) CHECK(f.trigger_time_ns - frames[i - 1].trigger_time_ns == 50000000);
  }
  const auto s = rig->camera().Stats();
  CHECK(s.sync.pairs == 100);
  CHECK(s.sync.dropped_left + s.sync.dropped_right + s.sync.dropped_both == 0);
  CHECK(s.no_buffer_drops == 0);
}

TEST_CASE("sim: the same config renders the same images and stamps") {
  SimRigConfig c = SmallConfig();
  c.noise_amplitude = 3;
  c.faults.drop_left = 0.1;
  c.faults.timestamp_jitter_ns = 50000;
  auto a = StartedRig(c);
  auto b = StartedRig(c);
  for (int i = 0; i < 10; ++i) {
    StereoFrame fa, fb;
    REQUIRE_OK(a->camera().WaitPair(1000000000, &fa));
    REQUIRE_OK(b->camera().WaitPair(1000000000, &fb));
    CHECK(fa.left_meta.timestamp_ns == fb.left_meta.timestamp_ns);
    CHECK(fa.trigger_sequence == fb.trigger_sequence);
    CHECK(std::memcmp(fa.left.data, fb.left.data, 188 * 120) == 0);
    CHECK(std::memcmp(fa.right.data, fb.right.data, 188 * 120) == 0);
    REQUIRE_OK(a->camera().Release(fa));
    REQUIRE_OK(b->camera().Release(fb));
  }
}

TEST_CASE("sim: full-size frames are textured, grey, and differ left to right") {
  SimRigConfig c;  // 752x480 defaults
  auto rig = StartedRig(c);
  StereoFrame f;
  REQUIRE_OK(rig->camera().WaitPair(1000000000, &f));
  CHECK(f.left.width == 752);
  CHECK(f.left.height == 480);
  CHECK(f.left.stride >= 752);
  CHECK(StdDev(f.left) > 25.0);
  CHECK(StdDev(f.right) > 25.0);
  CHECK(std::memcmp(f.left.data, f.right.data, 752 * 480) != 0);
  CHECK(f.left_meta.flags == swba::hal::kImageOk);
  REQUIRE_OK(rig->camera().Release(f));
}

TEST_CASE("sim: ground truth poses follow the corridor at 1 m/s and observations are consistent") {
  SimRigConfig c;
  auto rig = StartedRig(c);
  SimGroundTruth previous;
  swba::StaticVector<GtObservation, 4096> obs;
  for (int i = 0; i < 3; ++i) {
    StereoFrame f;
    REQUIRE_OK(rig->camera().WaitPair(1000000000, &f));
    SimGroundTruth gt;
    REQUIRE_OK(rig->camera().GroundTruth(f, &gt));
    CHECK(std::fabs(gt.pose.rotation_wc.norm() - 1.0) < 1e-9);
    if (i > 0) {
      CHECK(gt.time_ns - previous.time_ns == 50000000);
      CHECK((gt.pose.position_w - previous.pose.position_w).norm() == Approx(0.05).margin(0.005));
    }
    previous = gt;
    REQUIRE_OK(rig->camera().Observations(f, obs));
    REQUIRE(obs.size() > 50);
    // The rendered images agree with the projections: the left pixel of a point looks like
    // its right pixel (same surface, same texture), far more than two random pixels do.
    double diff = 0.0, random_diff = 0.0;
    int n = 0;
    const auto& cal = rig->camera().calibration();
    for (const GtObservation& o : obs) {
      CHECK(o.u_left - o.u_right == Approx(cal.fx * cal.baseline_m / o.depth_m).epsilon(1e-9));
      const int ul = static_cast<int>(std::lround(o.u_left)), ur = static_cast<int>(std::lround(o.u_right));
      const int v = static_cast<int>(std::lround(o.v_left));
      if (ul < 1 || ur < 1 || v < 1 || ul > 750 || ur > 750 || v > 478) continue;
      diff += std::abs(f.left.At(ul, v) - f.right.At(ur, v));
      random_diff += std::abs(f.left.At(ul, v) - f.right.At((ur * 7 + 101) % 752, (v * 3 + 57) % 480));
      ++n;
    }
    REQUIRE(n > 20);
    CHECK(diff / n < 0.5 * random_diff / n);
    REQUIRE_OK(rig->camera().Release(f));
  }
  // The corridor loop closes: one lap later the pose is the same.
  SimWorld& w = const_cast<SimWorld&>(rig->camera().world());
  const double lap = 2.0 * (16 + 10) - 8 * 0.8 + 2 * 3.14159265358979323846 * 0.8;
  CHECK((w.PoseAt(5.0).position_w - w.PoseAt(5.0 + lap).position_w).head<2>().norm() < 1e-9);
  CHECK(w.DurationS() == Approx(3 * lap));
}

TEST_CASE("sim: every scenario renders trackable texture, the textureless stretch does not") {
  const SimScenario all[] = {SimScenario::kCorridorLoop,  SimScenario::kOutdoorDrive,
                             SimScenario::kAggressiveRotation, SimScenario::kPureRotation,
                             SimScenario::kTextureless,   SimScenario::kStandingStill,
                             SimScenario::kLeaveView,     SimScenario::kSpin180,
                             SimScenario::kTextureRich};
  for (SimScenario sc : all) {
    INFO(SimScenarioName(sc));
    SimWorld world;
    REQUIRE_OK(world.Build(sc, 3, SmallConfig().calibration));
    std::vector<std::uint8_t> buf(188 * 120);
    swba::MutableImageView im{buf.data(), 188, 120, 188};
    world.Render(world.PoseAt(2.0), 0, 0, im);
    CHECK(StdDev(im.View()) > 20.0);
    if (sc == SimScenario::kTextureless) {
      world.Render(world.PoseAt(20.0), 0, 0, im);  // x = 21.5 m: looking down the blank part
      const double sd = StdDev(im.View());
      world.Render(world.PoseAt(2.0), 0, 0, im);
      CHECK(sd < 0.5 * StdDev(im.View()));
    }
    if (sc == SimScenario::kLeaveView) {
      world.Render(world.PoseAt(6.5), 0, 0, im);  // tilted up to 85 degrees: only sky
      CHECK(StdDev(im.View()) < 12.0);            // the sky's vertical ramp, nothing else
    }
  }
}

TEST_CASE("sim: the degenerate scenarios move as their names say") {
  const auto cal = SmallConfig().calibration;
  SimWorld still;
  REQUIRE_OK(still.Build(SimScenario::kStandingStill, 1, cal));
  CHECK(still.DurationS() >= 60.0);
  for (double t = 0; t < 90; t += 7.3) {
    CHECK((still.PoseAt(t).position_w - still.PoseAt(0).position_w).norm() == 0.0);
    CHECK(still.PoseAt(t).rotation_wc.coeffs() == still.PoseAt(0).rotation_wc.coeffs());
  }
  SimWorld spin;
  REQUIRE_OK(spin.Build(SimScenario::kSpin180, 1, cal));
  CHECK(spin.PoseAt(1.0).rotation_wc.angularDistance(spin.PoseAt(5.0).rotation_wc) == Approx(3.14159265).margin(1e-6));
  CHECK(spin.PoseAt(1.0).rotation_wc.angularDistance(spin.PoseAt(10.0).rotation_wc) < 1e-9);
  double peak = 0.0;
  for (double t = 0; t < 14; t += 0.05) {
    CHECK((spin.PoseAt(t).position_w - spin.PoseAt(0).position_w).norm() == 0.0);  // in place
    peak = std::fmax(peak, spin.PoseAt(t).rotation_wc.angularDistance(spin.PoseAt(t + 0.05).rotation_wc) / 0.05);
  }
  CHECK(peak > 2.4);  // [rad/s]
  SimWorld rich, corridor;
  REQUIRE_OK(rich.Build(SimScenario::kTextureRich, 1, cal));
  REQUIRE_OK(corridor.Build(SimScenario::kCorridorLoop, 1, cal));
  CHECK(rich.plane_count() > corridor.plane_count());
}

TEST_CASE("sim: rotation scenarios rotate, pure rotation does not translate") {
  SimWorld world;
  REQUIRE_OK(world.Build(SimScenario::kPureRotation, 1, SmallConfig().calibration));
  CHECK((world.PoseAt(0.0).position_w - world.PoseAt(7.0).position_w).norm() < 1e-12);
  CHECK(world.PoseAt(0.0).rotation_wc.angularDistance(world.PoseAt(3.0).rotation_wc) > 0.3);
  SimWorld fast;
  REQUIRE_OK(fast.Build(SimScenario::kAggressiveRotation, 1, SmallConfig().calibration));
  double peak = 0.0;
  for (double t = 0; t < 10; t += 0.05) {
    peak = std::fmax(peak, fast.PoseAt(t).rotation_wc.angularDistance(fast.PoseAt(t + 0.05).rotation_wc) / 0.05);
  }
  CHECK(peak > 2.5);  // [rad/s]
}

TEST_CASE("sim: bad configs are refused with a status") {
  SimRigConfig c = SmallConfig();
  c.faults.drop_left = 1.5;
  SimRig bad(c);
  CHECK(bad.Open().code() == StatusCode::kInvalidArgument);
  SimRig rig(SmallConfig());
  swba::hal::StereoFrame f;
  CHECK(rig.camera().Configure(CameraFor(SmallConfig())).code() == StatusCode::kFailedPrecondition);
  REQUIRE_OK(rig.Open());
  auto cc = CameraFor(SmallConfig());
  cc.format = swba::hal::PixelFormat::kYuyv;
  CHECK(rig.camera().Configure(cc).code() == StatusCode::kNotSupported);
  cc = CameraFor(SmallConfig());
  cc.width = 640;
  CHECK(rig.camera().Configure(cc).code() == StatusCode::kNotSupported);
  CHECK(rig.camera().WaitPair(0, &f).code() == StatusCode::kFailedPrecondition);
  CHECK(rig.camera().Start().code() == StatusCode::kFailedPrecondition);
}

// GIVEN one fault class at a time, WHEN streaming, THEN the sync counts exactly what the
// sim injected, and no pair is ever mismatched.
TEST_CASE("sim faults: each class is counted exactly") {
  struct Case {
    const char* name;
    void (*set)(SimRigConfig&);
  };
  const Case cases[] = {
      {"drop left", [](SimRigConfig& c) { c.faults.drop_left = 0.07; }},
      {"drop right", [](SimRigConfig& c) { c.faults.drop_right = 0.07; }},
      {"drop both", [](SimRigConfig& c) { c.faults.drop_both = 0.07; }},
      {"missed pulse", [](SimRigConfig& c) { c.faults.missed_pulse = 0.07; }},
      {"lost pulse record", [](SimRigConfig& c) { c.faults.lost_pulse_record = 0.07; }},
      {"duplicate", [](SimRigConfig& c) { c.faults.duplicate_buffer = 0.07; }},
      {"black", [](SimRigConfig& c) { c.faults.black_frame = 0.07; }},
      {"saturated", [](SimRigConfig& c) { c.faults.saturated_frame = 0.07; }},
      {"jump", [](SimRigConfig& c) { c.faults.timestamp_jump = 0.07; }},
      {"jitter inside window", [](SimRigConfig& c) { c.faults.timestamp_jitter_ns = 90000; }},
      {"right delayed by more than a period", [](SimRigConfig& c) { c.faults.right_delivery_delay_ns = 70000000; c.sync.grace_ns = 100000000; }},
  };
  for (const Case& k : cases) {
    INFO(k.name);
    SimRigConfig c = SmallConfig();
    c.render = false;
    k.set(c);
    auto rig = StartedRig(c);
    std::vector<StereoFrame> frames;
    const int want = 60 * kScale;
    Pump(*rig, want, &frames);
    const auto s = rig->camera().Stats().sync;
    const auto inj = rig->camera().InjectedFaults();
    const auto cs = rig->camera().Stats();
    for (const auto& f : frames) {
      // Mismatch is impossible: both images come from the same pulse.
      CHECK(f.left_meta.timestamp_ns - f.trigger_time_ns >= 0);
      CHECK(f.right_meta.timestamp_ns - f.trigger_time_ns <= 2000000);
    }
    CHECK(s.left.sequence_gaps == inj.dropped_left + inj.dropped_both);
    CHECK(s.right.sequence_gaps == inj.dropped_right + inj.dropped_both);
    CHECK(s.dropped_both == inj.dropped_both + inj.missed_pulses);
    CHECK(s.trigger_sequence_gaps == inj.lost_pulse_records);
    CHECK(s.left.unmatched + s.right.unmatched == 2 * inj.lost_pulse_records + inj.timestamp_jumps);
    CHECK(s.left.duplicated + s.right.duplicated == inj.duplicated);
    CHECK(cs.black_frames == inj.black);
    CHECK(cs.saturated_frames == inj.saturated);
    if (std::string(k.name) == "jump") {
      CHECK(s.dropped_left + s.dropped_right == inj.timestamp_jumps);
    } else {
      CHECK(s.dropped_left == inj.dropped_left);
      CHECK(s.dropped_right == inj.dropped_right);
    }
    CHECK(s.left.out_of_order + s.right.out_of_order + s.left.late + s.right.late == 0);
    CHECK(s.output_overflow == 0);
    CHECK(cs.no_buffer_drops == 0);
    // Every pulse is accounted for: a pair, or one of the drop classes.
    const std::uint64_t pulses = rig->trigger().Stats().pulses_issued;
    CHECK(s.trigger_pulses + inj.lost_pulse_records == pulses);
    // Every pulse offered is a pair or a counted drop, but for the last few still pending.
    const std::uint64_t resolved = s.pairs + s.dropped_left + s.dropped_right + s.dropped_both;
    CHECK(resolved <= s.trigger_pulses);
    CHECK(resolved + 4 >= s.trigger_pulses);
    const bool any_injected = inj.dropped_left + inj.dropped_right + inj.dropped_both + inj.missed_pulses +
                                  inj.lost_pulse_records + inj.duplicated + inj.black + inj.saturated +
                                  inj.timestamp_jumps > 0;
    const bool clean_case = std::string(k.name).find("jitter") != std::string::npos ||
                            std::string(k.name).find("delayed") != std::string::npos;
    CHECK(any_injected != clean_case);
    if (clean_case) CHECK(s.pairs == static_cast<std::uint64_t>(want));
  }
}

TEST_CASE("sim faults: a vanishing device is reported once, recovers, and streams again") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  c.faults.vanish_at_pulse = 20;
  c.faults.vanish_pulses = 10;
  auto rig = StartedRig(c);
  int lost = 0, ok = 0, timeouts = 0;
  std::uint64_t last_sequence = 0;
  for (int i = 0; i < 80; ++i) {
    StereoFrame f;
    const swba::Status s = rig->camera().WaitPair(200000000, &f);
    if (s.code() == StatusCode::kDeviceLost) {
      ++lost;
      continue;
    }
    if (s.code() == StatusCode::kTimeout) {
      ++timeouts;  // nothing comes while the device is gone
      continue;
    }
    REQUIRE_OK(s);
    ++ok;
    last_sequence = f.left_meta.sequence;
    CHECK(f.left_meta.sequence == f.right_meta.sequence);
    REQUIRE_OK(rig->camera().Release(f));
  }
  const auto st = rig->camera().Stats();
  CHECK(lost == 1);
  CHECK(st.device_lost == 1);
  CHECK(st.device_recovered == 1);
  CHECK(timeouts > 0);
  CHECK(ok == 80 - 1 - timeouts);
  CHECK(last_sequence < 80);  // sequences restarted after the device came back
  CHECK(st.sync.left.out_of_order == 0);
}

TEST_CASE("sim: holding every buffer drops new frames (counted) and recovers on release") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  c.buffers_per_side = 3;
  auto rig = StartedRig(c);
  std::vector<StereoFrame> held;
  for (int i = 0; i < 3; ++i) {
    StereoFrame f;
    REQUIRE_OK(rig->camera().WaitPair(200000000, &f));
    held.push_back(f);
  }
  StereoFrame f;
  CHECK(rig->camera().WaitPair(500000000, &f).code() == StatusCode::kTimeout);
  CHECK(rig->camera().Stats().no_buffer_drops > 0);
  for (const auto& h : held) REQUIRE_OK(rig->camera().Release(h));
  CHECK(rig->camera().Release(held[0]).code() == StatusCode::kNotFound);  // double release
  CHECK(rig->camera().Stats().release_errors == 1);
  REQUIRE_OK(rig->camera().WaitPair(200000000, &f));
  REQUIRE_OK(rig->camera().Release(f));
}

TEST_CASE("sim: timeouts are in virtual time") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  auto rig = StartedRig(c);
  StereoFrame f;
  REQUIRE_OK(rig->camera().WaitPair(200000000, &f));
  REQUIRE_OK(rig->camera().Release(f));
  const std::int64_t t0 = rig->clock().NowNs();
  CHECK(rig->camera().WaitPair(1000000, &f).code() == StatusCode::kTimeout);
  CHECK(rig->clock().NowNs() - t0 == 1000000);
  CHECK(rig->camera().Stats().timeouts == 1);
}

TEST_CASE("sim: free-running mode pairs by timestamp") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  c.faults.drop_right = 0.1;
  auto rig = StartedRig(c, false);
  std::vector<StereoFrame> frames;
  REQUIRE(Pump(*rig, 40, &frames) == 40);
  for (const auto& f : frames) {
    CHECK_FALSE(f.triggered);
    CHECK(f.left_meta.sequence == f.right_meta.sequence);
    CHECK(f.right_meta.timestamp_ns - f.left_meta.timestamp_ns == c.right_extra_delay_ns + c.free_running_offset_ns);
  }
  CHECK(rig->camera().Stats().sync.dropped_right == rig->camera().InjectedFaults().dropped_right);
}

TEST_CASE("sim: no allocation over thousands of pairs with faults") {
  SimRigConfig c = SmallConfig();
  c.noise_amplitude = 2;
  c.faults.drop_left = 0.02;
  c.faults.duplicate_buffer = 0.02;
  c.faults.lost_pulse_record = 0.01;
  c.faults.timestamp_jump = 0.01;
  c.faults.vanish_at_pulse = 100;
  c.faults.vanish_pulses = 5;
  auto rig = StartedRig(c);
  swba::StaticVector<GtObservation, 4096> obs;
  const int n = 500 * kScale;
  int pairs = 0;
  swba::alloc_guard::NoAllocScope scope;
  for (int i = 0; i < n; ++i) {
    StereoFrame f;
    const swba::Status s = rig->camera().WaitPair(200000000, &f);
    if (!s.ok()) continue;
    SimGroundTruth gt;
    (void)rig->camera().GroundTruth(f, &gt);
    if (i % 50 == 0) (void)rig->camera().Observations(f, obs);
    (void)rig->camera().Release(f);
    ++pairs;
  }
  REQUIRE_NO_ALLOCATIONS(scope);
  CHECK(pairs > n * 9 / 10);
  std::printf("sim: %d pairs (188x120, faults on) with 0 allocations\n", pairs);
}

TEST_CASE("sim faults: the device also vanishes and recovers in free-running mode") {
  SimRigConfig c = SmallConfig();
  c.render = false;
  c.faults.vanish_at_pulse = 10;
  c.faults.vanish_pulses = 4;
  auto rig = StartedRig(c, false);
  int lost = 0, ok = 0;
  for (int i = 0; i < 40; ++i) {
    StereoFrame f;
    const swba::Status s = rig->camera().WaitPair(100000000, &f);
    if (s.code() == StatusCode::kDeviceLost) ++lost;
    if (!s.ok()) continue;
    ++ok;
    REQUIRE_OK(rig->camera().Release(f));
  }
  CHECK(lost == 1);
  CHECK(rig->camera().Stats().device_recovered == 1);
  CHECK(ok > 20);
}
