// Recording on the simulated board (firmware_like/app/recorder.hpp), GIVEN/WHEN/THEN:
// swba_record's loop round-trips through the replay bit for bit, no heap on either thread
// over thousands of frames, the estimator's output on the replay equals the live run's,
// SIGINT and a full disk leave a folder that replays up to its last complete pair.
#include <catch2/catch.hpp>

#include <errno.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "estimator/camera/calibration.hpp"
#include "firmware_like/app/app.hpp"
#include "firmware_like/app/recorder.hpp"
#include "record_test_util.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;
using swba::test::Frames;
namespace fs = std::filesystem;

namespace {

AppConfig SimRecordConfig(const std::string& record_dir, const char* out, std::uint64_t frames) {
  AppConfig c;
  c.board = BoardKind::kSim;
  c.loop.max_frames = frames;
  c.loop.deterministic = true;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 4000;
  c.sim.timestamp_jitter_ns = 20000;
  c.sim.drop_left = 0.02;  // the recording holds what the sync delivered
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  std::snprintf(c.record.directory, sizeof(c.record.directory), "%s", record_dir.c_str());
  return c;
}

struct Digests {
  std::vector<test::PairDigest> pairs;  // reserved up front: the hook runs with the heap forbidden
};
void DigestHook(void* ctx, const hal::StereoFrame& f) {
  Digests* d = static_cast<Digests*>(ctx);
  if (d->pairs.size() < d->pairs.capacity()) d->pairs.push_back(test::DigestOf(f));
}

struct Run {
  std::vector<FrameRecord> records;
  LoopHealth health;
  std::uint64_t allocations = 0;
  drivers::PairRecorderStats recorded;
  drivers::RecordEnd end = drivers::RecordEnd::kNotStarted;
};

// App + Recorder wired as RunApplication wires them; `storage` null: the real files.
Run RunApp(const AppConfig& c, drivers::RecordStorage* storage = nullptr, App::FrameHook hook = nullptr,
           const volatile std::sig_atomic_t* stop = nullptr) {
  auto app = std::make_unique<App>();
  ConfigError err;
  const Status s = app->Init(c, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  auto rec = std::make_unique<Recorder>();
  if (c.record.directory[0] != '\0') {
    REQUIRE_OK(rec->Start(c, &app->board(), storage));
    app->SetRecorder(rec.get());
  }
  if (hook != nullptr) app->SetFrameHook(hook, nullptr);
  REQUIRE_OK(app->Arm());
  app->Run(stop);
  REQUIRE_OK(app->Shutdown());
  Run r;
  if (rec->started()) (void)rec->Stop();
  r.records.assign(app->records(), app->records() + app->record_count());
  r.health = app->health();
  r.allocations = app->allocations_after_init();
  r.recorded = rec->stats();
  r.end = rec->end();
  return r;
}

bool SamePose(const SE3& a, const SE3& b) {
  const Mat4 ma = a.Matrix(), mb = b.Matrix();
  return std::memcmp(ma.data(), mb.data(), sizeof(double) * 16) == 0;
}

}  // namespace

TEST_CASE("GIVEN the sim board WHEN swba_record's loop records it THEN the replay delivers the same images and stamps") {
  const std::string dir = test::FreshDir("record_sim");
  AppConfig c = SimRecordConfig(dir, "test_record_out/sim", 0);
  Board* board = SimBoard();
  REQUIRE_OK(board->Init(c));
  Recorder rec;
  REQUIRE_OK(rec.Start(c, board));
  Digests live;
  live.pairs.reserve(200);
  RecordLoopOptions o;
  o.frames = Frames(100, 60, 10);
  o.pair_hook = DigestHook;
  o.pair_hook_ctx = &live;
  const RecordLoopResult r = RunRecordLoop(board, &rec, o);
  REQUIRE_OK(rec.Stop());
  CHECK(r.end == RecordLoopEnd::kFrames);
  CHECK(r.pairs == o.frames);
  CHECK(r.allocations == 0);
  const drivers::PairRecorderStats s = rec.stats();
  CHECK(s.written == o.frames);  // a virtual clock: the loop waited, nothing was dropped
  CHECK(s.dropped_oldest == 0);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  REQUIRE(back.size() == live.pairs.size());
  for (std::size_t i = 0; i < back.size(); ++i) REQUIRE(back[i] == live.pairs[i]);
  CHECK(test::CountRows(dir + "/mav0/trigger0/data.csv") == o.frames);
  CHECK(test::CountRows(dir + "/mav0/state_groundtruth_estimate0/data.csv") == o.frames);
  // The sensor.yaml pair reads back as the sim rig's calibration, rectified.
  StereoCalibration back_cal;
  REQUIRE_OK(LoadEurocStereoCalibration((dir + "/mav0/cam0/sensor.yaml").c_str(),
                                        (dir + "/mav0/cam1/sensor.yaml").c_str(), &back_cal));
  const StereoCalibration& live_cal = board->calibration();
  CHECK(back_cal.rectified);
  CHECK(back_cal.left.fx == live_cal.left.fx);
  CHECK(back_cal.left.cx == live_cal.left.cx);
  CHECK(back_cal.left.cy == live_cal.left.cy);
  CHECK(back_cal.Baseline() == live_cal.Baseline());
  CHECK(back_cal.rate_hz == live_cal.rate_hz);
  fs::remove_all(dir);
}

TEST_CASE("GIVEN a recorder slower than the sim WHEN thousands of frames pass THEN no heap on either thread, drops counted") {
  const std::string dir = test::FreshDir("record_many");
  AppConfig c = SimRecordConfig(dir, "test_record_out/many", 0);
  c.width = 160;  // small images: the rendering, not the recorder, is what takes the time
  c.height = 120;
  c.record.queue_slots = 4;
  Board* board = SimBoard();
  REQUIRE_OK(board->Init(c));
  Recorder rec;
  REQUIRE_OK(rec.Start(c, board));
  RecordLoopOptions o;
  o.frames = Frames(2000, 300, 30);
  o.wait_on_virtual_time = false;  // as on a live rig: a full queue drops its oldest pair
  const RecordLoopResult r = RunRecordLoop(board, &rec, o);
  REQUIRE_OK(rec.Stop());
  CHECK(r.allocations == 0);
  const drivers::PairRecorderStats s = rec.stats();
  INFO("written " << s.written << ", dropped " << s.dropped_oldest);
  CHECK(s.offered == o.frames);
  CHECK(s.written + s.dropped_oldest + s.out_of_order == o.frames);
  CHECK(s.written > 0);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  CHECK(back.size() == s.written);
  fs::remove_all(dir);
}

TEST_CASE("GIVEN swba_fw recording on sim WHEN the recording is replayed THEN the estimator's output is bit-identical") {
  const std::string dir = test::FreshDir("record_fw");
  AppConfig live = SimRecordConfig(dir, "test_record_out/live", Frames(60, 40, 10));
  live.record.queue_slots = 128;  // more than the frames: the writer's pace cannot drop any
  const Run a = RunApp(live);
  CHECK(a.allocations == 0);
  CHECK(a.recorded.dropped_oldest == 0);
  CHECK(a.recorded.written == a.health.pairs);
  REQUIRE(a.health.dropped_late == 0);  // deterministic: every delivered pair was estimated

  AppConfig replay = SimRecordConfig("", "test_record_out/replayed", 0);
  replay.board = BoardKind::kReplay;
  std::snprintf(replay.replay.root, sizeof(replay.replay.root), "%s", dir.c_str());
  replay.loop.drop_late_frames = false;
  const Run b = RunApp(replay);
  CHECK(b.allocations == 0);
  REQUIRE(b.records.size() == a.records.size());
  // The estimator's output bit for bit. The ground truth read back (for the evaluation; the
  // first pose seeds the estimator and is identical, as the poses show) may differ in the
  // last bit: the replay normalises the recorded unit quaternion once more.
  std::size_t differ = 0;
  double truth_diff = 0.0;
  for (std::size_t i = 0; i < a.records.size(); ++i) {
    const FrameRecord& x = a.records[i];
    const FrameRecord& y = b.records[i];
    if (x.t_ns != y.t_ns || !SamePose(x.T_wc, y.T_wc) || x.keyframe != y.keyframe || x.tracked != y.tracked ||
        x.quality != y.quality || x.observations != y.observations || !y.has_truth) {
      UNSCOPED_INFO("frame " << i << " differs");
      ++differ;
    }
    truth_diff = std::max(truth_diff, (x.T_wc_truth.Matrix() - y.T_wc_truth.Matrix()).cwiseAbs().maxCoeff());
  }
  CHECK(differ == 0);
  CHECK(truth_diff < 1e-14);
  CHECK(SamePose(a.records[0].T_wc_truth, b.records[0].T_wc_truth));
  CHECK(test::ReadFile("test_record_out/live/trajectory.tum") == test::ReadFile("test_record_out/replayed/trajectory.tum"));
  fs::remove_all(dir);
}

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
void RaiseAt30(void*, App& app, const FrameRecord&) {
  if (app.health().frames == Frames(30, 10)) std::raise(SIGINT);
}
}  // namespace

TEST_CASE("GIVEN SIGINT while swba_fw records THEN the folder replays every pair delivered up to the stop") {
  const std::string dir = test::FreshDir("record_sigint");
  AppConfig c = SimRecordConfig(dir, "test_record_out/sigint", 0);  // until stopped
  c.record.queue_slots = 64;
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old {};
  sigaction(SIGINT, &sa, &old);
  g_stop = 0;
  const Run r = RunApp(c, nullptr, RaiseAt30, &g_stop);
  sigaction(SIGINT, &old, nullptr);
  CHECK(r.end == drivers::RecordEnd::kStopped);
  CHECK(r.health.frames >= Frames(30, 10));
  CHECK(r.recorded.written == r.health.pairs);  // the drained pairs too
  CHECK(r.allocations == 0);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  CHECK(back.size() == r.recorded.written);
  fs::remove_all(dir);
}

TEST_CASE("GIVEN the disk fills while swba_fw records THEN estimation goes on and the folder replays the pairs written") {
  const std::string dir = test::FreshDir("record_full");
  AppConfig c = SimRecordConfig(dir, "test_record_out/full", Frames(60, 30, 10));
  c.record.queue_slots = 128;  // more than the pairs: none is dropped before the failure
  const int fail_pair = static_cast<int>(Frames(20, 10, 4));
  test::FaultyStorage storage(test::FaultyStorage::Op::kWriteFile, 2 + 2 * fail_pair + 1, ENOSPC);  // 2: the sensor.yaml
  storage.Arm();
  const Run r = RunApp(c, &storage);
  CHECK(storage.injected());
  CHECK(r.end == drivers::RecordEnd::kDiskFull);
  CHECK(r.health.frames == c.loop.max_frames);  // the loop never noticed
  CHECK(r.recorded.written == static_cast<std::uint64_t>(fail_pair));
  CHECK(r.recorded.written + r.recorded.not_recorded == r.health.pairs);
  CHECK(r.allocations == 0);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  CHECK(back.size() == static_cast<std::size_t>(fail_pair));
  fs::remove_all(dir);
}
