// The application loop against the simulated board (GIVEN/WHEN/THEN): every frame gets a
// pose, no heap after init over thousands of frames, late frames are dropped instead of
// queued, tracking loss re-initialises, SIGINT stops cleanly, same input -> same output.
#include <catch2/catch.hpp>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "firmware_like/app/app.hpp"
#include "firmware_like/app/run.hpp"
#include "app_run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

using swba::test::ReadFile;

// Under qemu (make test-arm) a rendered frame takes ~1 s: the sequences are shortened there,
// and the scenarios that need a long stretch are skipped with a message (test_length.hpp).
using swba::test::Frames;
using swba::test::kEmulated;
#define SWBA_SKIP_WHEN_EMULATED()                                                          \
  do {                                                                                     \
    if (kEmulated) {                                                                       \
      std::printf("SWBA-SKIP: too long under emulation (runs on the host)\n");             \
      return;                                                                              \
    }                                                                                      \
  } while (0)
#define SWBA_SKIP_WHEN_SLOW()                                                                      \
  do {                                                                                             \
    if (swba::test::kSlowBuild) {                                                                  \
      std::printf("SWBA-SKIP: too long under emulation and the sanitizers (runs on the host)\n");  \
      return;                                                                                      \
    }                                                                                              \
  } while (0)

AppConfig SimConfig(const char* out, std::uint64_t frames) {
  AppConfig c;
  c.board = BoardKind::kSim;
  c.loop.max_frames = frames;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 10000;
  // Under qemu every frame takes longer than the budget: charging that to the virtual clock
  // would make the tests about the emulator's speed.
  c.loop.charge_processing_time = !kEmulated;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  return c;
}

std::size_t CountLines(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::size_t n = 0;
  while (std::getline(f, line)) {
    if (!line.empty() && line[0] != '#') ++n;
  }
  return n;
}

FrameQuality r_quality_at(const App& app, std::size_t frame) { return app.records()[frame].quality; }

bool AllFinite(const App& app) {
  for (std::size_t i = 0; i < app.record_count(); ++i) {
    if (!app.records()[i].T_wc.Matrix().allFinite()) return false;
  }
  return true;
}

double MaxPositionError(const App& app) {
  double e = 0.0;
  for (std::size_t i = 0; i < app.record_count(); ++i) {
    const FrameRecord& r = app.records()[i];
    if (r.has_truth) e = std::max(e, (r.T_wc.translation() - r.T_wc_truth.translation()).norm());
  }
  return e;
}

}  // namespace

TEST_CASE("GIVEN the sim board WHEN 2000 frames run THEN every frame has a pose and nothing allocates after init") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/long", Frames(2000, 150, 30));
  c.sim.drop_left = c.sim.drop_right = 0.005;
  c.sim.timestamp_jitter_ns = 20000;
  // The flight-controller output on too (every frame, to a loopback port nobody reads):
  // its covariance, encoding and sends are inside the no-heap proof.
  c.mavlink.enabled = true;
  c.mavlink.rate_hz = 1000.0;
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  CHECK(app->allocations_after_init() == 0);
  CHECK(app->violations_after_init() == 0);
  const std::uint64_t n = c.loop.max_frames;
  CHECK(app->health().frames == n);
  CHECK(app->mavlink().health().sent == n);
  CHECK(app->mavlink().health().errors == 0);
  CHECK(app->record_count() == n);
  CHECK(CountLines("test_app_out/long/trajectory.tum") == n);
  CHECK(CountLines("test_app_out/long/frames.csv") == n + 1);  // with its header
  CHECK(AllFinite(*app));
  // The rig's corridor is ~100 m long per lap; the estimate stays within metres of it.
  CHECK(MaxPositionError(*app) < 5.0);
}

namespace {
struct Stall {
  std::uint64_t at_frame;
  std::int64_t ns;
  bool done = false;
};
void StallHook(void* ctx, App& app, const FrameRecord&) {
  auto* s = static_cast<Stall*>(ctx);
  if (!s->done && app.health().frames == s->at_frame) {
    app.board().ChargeProcessing(s->ns);  // as if this frame had taken s->ns to process
    s->done = true;
  }
}
}  // namespace

TEST_CASE("GIVEN a stall of 230 ms on the sim board WHEN the frames queued behind it arrive THEN they are dropped, not queued") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/stall", Frames(120, 30));
  // Only the injected stall makes frames late (not this machine's speed: under qemu every
  // frame takes longer than the budget).
  c.loop.charge_processing_time = false;
  Stall stall{Frames(50, 12), 230000000};
  app->SetFrameHook(StallHook, &stall);
  test::RunApp(*app, c);
  // At 20 Hz, 230 ms of stall leaves 4 frames older than the 50 ms budget.
  CHECK(app->health().dropped_late >= 3);
  CHECK(app->health().dropped_late <= 5);
  CHECK(app->health().frames == c.loop.max_frames);
  CHECK(app->health().frames + app->health().dropped_late == app->health().pairs);
  CHECK(app->allocations_after_init() == 0);
  CHECK(AllFinite(*app));
  // After the drop the loop is back to fresh frames: every frame was young when processed.
  for (std::size_t i = 0; i < app->record_count(); ++i) CHECK(app->records()[i].age_ms < 50.0f);
}

TEST_CASE("GIVEN a stall of 230 ms in a replay THEN the frames behind it are dropped, not queued") {
  SWBA_SKIP_WHEN_EMULATED();
  const std::string root = swba::test::DataDir() + "/euroc_v101_micro";
  SWBA_REQUIRE_DATA(root + "/mav0/cam0/data.csv");
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/stall_replay", 0);
  c.board = BoardKind::kReplay;
  std::snprintf(c.replay.root, sizeof(c.replay.root), "%s", root.c_str());
  c.loop.charge_processing_time = false;  // only the injected stall makes frames late
  Stall stall{30, 230000000};
  app->SetFrameHook(StallHook, &stall);
  CHECK(test::RunApp(*app, c) == RunEnd::kEndOfData);
  // At 20 Hz, 230 ms of stall leaves 4 frames older than the 50 ms budget.
  CHECK(app->health().dropped_late >= 3);
  CHECK(app->health().dropped_late <= 5);
  CHECK(app->health().frames + app->health().dropped_late == app->health().pairs);
  CHECK(app->allocations_after_init() == 0);
  CHECK(AllFinite(*app));
  for (std::size_t i = 35; i < app->record_count(); ++i) CHECK(app->records()[i].age_ms < 50.0f);
}

TEST_CASE("GIVEN a budget below the processing time THEN frames count as deadline misses and the solver stops early") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/budget", Frames(80, 20));
  c.loop.budget_ms = 0.2;
  c.loop.solver_reserve_ms = 0.0;
  c.loop.drop_late_frames = false;       // keep every frame: count the misses
  c.loop.charge_processing_time = false;
  test::RunApp(*app, c);
  CHECK(app->health().frames == c.loop.max_frames);
  CHECK(app->health().deadline_misses > c.loop.max_frames / 2);
  CHECK(app->estimator_health().solver_deadline > 0);
  CHECK(AllFinite(*app));
  CHECK(app->allocations_after_init() == 0);
}

TEST_CASE("GIVEN a textureless stretch WHEN tracking is lost THEN degraded poses are published and the map re-initialises") {
  SWBA_SKIP_WHEN_SLOW();
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/textureless", 900);
  c.sim.scenario = 4;  // drivers::SimScenario::kTextureless
  c.loop.reinit_after_degraded = 10;
  test::RunApp(*app, c);
  const LoopHealth& h = app->health();
  INFO("degraded " << h.degraded << " reinit " << h.reinitialisations);
  CHECK(h.frames == 900);  // a pose for every frame, lost or not
  CHECK(h.degraded > 0);
  CHECK(h.reinitialisations >= 1);
  CHECK(AllFinite(*app));
  CHECK(app->allocations_after_init() == 0);
  // Once texture is back, tracking is good again.
  bool good_after_loss = false, seen_degraded = false;
  for (std::size_t i = 0; i < app->record_count(); ++i) {
    const FrameQuality q = app->records()[i].quality;
    if (q == FrameQuality::kDegraded) seen_degraded = true;
    if (seen_degraded && q == FrameQuality::kGood) good_after_loss = true;
  }
  CHECK(good_after_loss);
}

TEST_CASE("GIVEN black frames (a covered lens) THEN they are counted as uninformative and the loop goes on") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/black", Frames(300, 30));
  c.sim.black_frame = 0.2;  // one side all black on 20% of the frames
  c.loop.deterministic = true;  // not about timing: a loaded host must not drop frames here
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  const LoopHealth& h = app->health();
  INFO("uninformative " << h.uninformative << " degraded " << h.degraded);
  CHECK(h.frames == c.loop.max_frames);
  CHECK(h.uninformative > c.loop.max_frames / 15);
  CHECK(h.frontend_errors == 0);
  CHECK(h.degraded >= h.uninformative);  // each published as a flagged motion-prior pose
  CHECK(AllFinite(*app));
  CHECK(MaxPositionError(*app) < 2.0);
  CHECK(app->allocations_after_init() == 0);
}

TEST_CASE("GIVEN a kidnapping jump THEN the jump is flagged degraded and tracking starts over on a new map") {
  SWBA_SKIP_WHEN_EMULATED();
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/kidnap", 500);
  c.sim.kidnap_at_frame = 200;
  c.sim.kidnap_jump_s = 30.0;  // 30 m further round the corridor, in one frame
  c.loop.reinit_after_degraded = 5;
  c.loop.deterministic = true;  // not about timing (under ctest -j2 beside a soak run, frames
                                // dropped late moved the outcome)
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  const LoopHealth& h = app->health();
  INFO("degraded " << h.degraded << " reinit " << h.reinitialisations);
  CHECK(h.frames == 500);
  // Nothing the map holds is visible after the jump: the frame falls back to the motion
  // model and the next keyframe starts a new map there (the window does it by itself).
  CHECK(h.degraded >= 1);
  // The jump's record, from the truth (frames dropped late before it, as in a slow
  // sanitizer build, move it past record 200).
  std::size_t jump = 0;
  for (std::size_t i = 1; i < app->record_count() && jump == 0; ++i) {
    const FrameRecord& a = app->records()[i - 1];
    const FrameRecord& b = app->records()[i];
    if ((b.T_wc_truth.translation() - a.T_wc_truth.translation()).norm() > 1.0) jump = i;
  }
  INFO("jump at record " << jump);
  REQUIRE(jump >= 150);
  bool degraded_at_jump = false;
  for (std::size_t i = jump; i < jump + 6; ++i) degraded_at_jump |= r_quality_at(*app, i) == FrameQuality::kDegraded;
  CHECK(degraded_at_jump);
  CHECK(AllFinite(*app));
  CHECK(app->allocations_after_init() == 0);
  // Tracking is good again at the end, and the motion from there on is right: the last 100
  // frames' displacement matches the ground truth's (VO cannot undo the jump itself).
  const FrameRecord* r = app->records();
  const std::size_t n = app->record_count();
  CHECK(r[n - 1].quality == FrameQuality::kGood);
  const Vec3 d_est = r[n - 1].T_wc.translation() - r[n - 101].T_wc.translation();
  const Vec3 d_gt = r[n - 1].T_wc_truth.translation() - r[n - 101].T_wc_truth.translation();
  CHECK(std::abs(d_est.norm() - d_gt.norm()) < 0.1 * d_gt.norm() + 0.05);
}

// Found by the 100k soak (outdoor_drive/realistic segment 1,
// replayed here without its faults): the jump went unflagged. The starved pool was full of
// far points: a distant facade matched at what was the stereo search's floor of 1 px (50 m),
// then moved out to hundreds of metres by the window solve. They fit any translation, so
// they tracked on through the jump (inliers 119 -> 98). Two fixes, each enough here: the
// near-inlier collapse test (inliers nearer than window.max_depth_m; measured: the jump
// flagged with the old front-end), and the stereo search from 0 px, which gives such points
// their sub-pixel disparity and so no landmark (now the inliers collapse, 95 -> 4).
TEST_CASE("GIVEN a starved pool on the road WHEN the rig jumps 19 m ahead THEN the jump is flagged") {
  SWBA_SKIP_WHEN_SLOW();
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/kidnap_road", 650);
  c.loop.deterministic = true;
  c.sim.scenario = 1;  // drivers::SimScenario::kOutdoorDrive
  c.sim.world_seed = 119;
  c.sim.kidnap_at_frame = 613;
  c.sim.kidnap_jump_s = 3.141;  // 18.8 m at 6 m/s
  c.window.max_landmarks = 128;
  c.frontend.grid_cell_px = 16;
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  std::size_t jump = 0;
  for (std::size_t i = 1; i < app->record_count() && jump == 0; ++i) {
    const FrameRecord& a = app->records()[i - 1];
    const FrameRecord& b = app->records()[i];
    if ((b.T_wc_truth.translation() - a.T_wc_truth.translation()).norm() > 5.0) jump = i;
  }
  REQUIRE(jump >= 600);
  const FrameRecord& before = app->records()[jump - 1];
  std::size_t flagged_at = 0;
  for (std::size_t i = jump; i < jump + 6 && flagged_at == 0; ++i) {
    if (r_quality_at(*app, i) == FrameQuality::kDegraded) flagged_at = i;
  }
  std::size_t degraded_before = 0;
  for (std::size_t i = 1; i < jump; ++i) degraded_before += r_quality_at(*app, i) == FrameQuality::kDegraded;
  std::printf("road jump at record %zu: inliers before %u, at the jump %u; flagged at %zu; degraded before it %zu; "
              "evicted %llu\n",
              jump, before.tracked, app->records()[jump].tracked, flagged_at, degraded_before,
              static_cast<unsigned long long>(app->estimator_health().landmarks_evicted));
  CHECK(app->estimator_health().landmarks_evicted > 0);  // the pool is starved
  CHECK(flagged_at != 0);
  CHECK(degraded_before < 20);
  CHECK(AllFinite(*app));
  CHECK(app->allocations_after_init() == 0);
}

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
void RaiseHook(void*, App& app, const FrameRecord&) {
  if (app.health().frames == Frames(40, 10)) std::raise(SIGINT);
}
}  // namespace

TEST_CASE("GIVEN SIGINT during the run THEN the loop stops, drains, flushes and reports a stop") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/signal", 0);  // 0: run until stopped
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old {};
  sigaction(SIGINT, &sa, &old);
  g_stop = 0;
  app->SetFrameHook(RaiseHook, nullptr);
  REQUIRE_OK(app->Init(c));
  REQUIRE_OK(app->Arm());
  CHECK(app->Run(&g_stop) == RunEnd::kStopRequested);
  REQUIRE_OK(app->Shutdown());
  sigaction(SIGINT, &old, nullptr);
  const std::uint64_t frames = app->health().frames;
  CHECK(frames >= Frames(40, 10));
  CHECK(frames <= Frames(40, 10) + 16);  // the drain is bounded by the buffers in flight
  CHECK(CountLines("test_app_out/signal/trajectory.tum") == frames);
  CHECK(app->allocations_after_init() == 0);
}

TEST_CASE("GIVEN the same config twice THEN the trajectories are bit-identical") {
  auto run = [](const char* out) {
    auto app = std::make_unique<App>();
    AppConfig c = SimConfig(out, Frames(300, 40, 16));
    c.loop.deterministic = true;  // no wall-clock deadline inside the solver
    c.sim.drop_left = 0.01;
    test::RunApp(*app, c);
    return ReadFile(std::string(out) + "/trajectory.tum");
  };
  const std::string a = run("test_app_out/det_a");
  const std::string b = run("test_app_out/det_b");
  CHECK(a.size() > 1000);  // 30 frames: ~2 kB
  CHECK(a == b);
}

TEST_CASE("a board that cannot initialise gives a clear error, not a crash") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/replay_missing", 10);
  c.board = BoardKind::kReplay;
  std::snprintf(c.replay.root, sizeof(c.replay.root), "/nonexistent/dataset");
  ConfigError err;
  const Status s = app->Init(c, &err);
  CHECK_FALSE(s.ok());
  INFO(err.text);
  CHECK(std::string(err.text).find("replay") != std::string::npos);
}

TEST_CASE("GIVEN the EuRoC micro sequence WHEN replayed THEN ATE stays under 3 cm with no heap after init") {
  const std::string root = swba::test::DataDir() + "/euroc_v101_micro";
  SWBA_REQUIRE_DATA(root + "/mav0/cam0/data.csv");
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/euroc", 0);
  c.board = BoardKind::kReplay;
  c.loop.drop_late_frames = false;
  std::snprintf(c.replay.root, sizeof(c.replay.root), "%s", root.c_str());
  CHECK(test::RunApp(*app, c) == RunEnd::kEndOfData);
  CHECK(app->health().frames == 95);
  CHECK(app->allocations_after_init() == 0);
  CHECK(MaxPositionError(*app) < 0.03);
}

TEST_CASE("GIVEN the sim board with timestamp jumps THEN the health line and the report show the device counters") {
  auto app = std::make_unique<App>();
  AppConfig c = SimConfig("test_app_out/devices", Frames(60, 20));
  c.sim.timestamp_jump = 0.2;  // one side's stamp off by 30 ms: unmatched frames
  c.output.quiet = true;
  RunFigures figures;
  REQUIRE(RunApplication(app.get(), c, "test_app", &figures) == 0);
  const DeviceCounters d = app->board().device_counters();
  const hal::CameraStats cs = app->board().camera().Stats();
  REQUIRE(d.has_trigger);
  CHECK_FALSE(d.has_capture);
  CHECK(d.trigger.pulses_issued > 0);
  REQUIRE(cs.sync.left.unmatched + cs.sync.right.unmatched > 0);
  char line[1024];
  app->FormatHealth(line, sizeof(line));
  const std::string health = std::string(line) + " ";
  INFO(health);
  using std::to_string;
  const std::vector<std::string> fields = {
      "loop_rt=0", "trig_rt=1", "trig_pulses=" + to_string(d.trigger.pulses_issued),
      "trig_overrun=" + to_string(d.trigger.records_overrun), "trig_late=" + to_string(d.trigger.deadlines_missed),
      "trig_line_err=0", "unmatched_l=" + to_string(cs.sync.left.unmatched),
      "unmatched_r=" + to_string(cs.sync.right.unmatched), "err_buf=0", "nonmono=0", "conv_err=0",
      "stream_restarts=0"};
  for (const std::string& field : fields) CHECK(health.find(" " + field + " ") != std::string::npos);
  const std::string json = ReadFile("test_app_out/devices/report.json");
  INFO(json);
  CHECK(json.find("\"unmatched_left\": " + to_string(cs.sync.left.unmatched) + ",") != std::string::npos);
  CHECK(json.find("\"unmatched_right\": " + to_string(cs.sync.right.unmatched)) != std::string::npos);
  CHECK(json.find("\"loop_realtime_scheduling\": false") != std::string::npos);
  CHECK(json.find("\"trigger\": {\"pulses\": " + to_string(d.trigger.pulses_issued) +
                  ", \"records_overrun\": 0, \"deadlines_missed\": 0, \"line_errors\": 0, \"realtime_scheduling\": true}") !=
        std::string::npos);
  CHECK(json.find("\"capture\"") == std::string::npos);  // the sim board has no V4L2 driver
}
