// The global correction on the second core (firmware_like/app/correction_thread.hpp,
// app_correction.cpp): the thread on synthetic keyframes (no heap after Start, a full queue
// refuses the newest; a backlog coalesced into one solve of the newest state in real-time
// mode), and the App on the simulated
// corridor (10 Hz, past one lap) with loop_closure enabled: corrections applied without a jump in the published
// stream, no heap in either thread, the corrected keyframes closer to the truth, and two
// runs in deterministic mode bit-identical.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/alloc_guard.hpp"
#include "firmware_like/app/app.hpp"
#include "firmware_like/app/correction_report.hpp"
#include "firmware_like/app/correction_thread.hpp"
#include "app_run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

using swba::test::ReadFile;

StereoPinhole TestCamera() {
  StereoPinhole cam;
  cam.fx = cam.fy = 400.0;
  cam.cx = 376.0;
  cam.cy = 240.0;
  cam.baseline = 0.11;
  cam.width = 752;
  cam.height = 480;
  return cam;
}

// Keyframe k of a straight line, 0.3 m apart, with its exact relative pose.
void FillKeyframe(std::uint64_t k, CorrectionKeyframe* kf) {
  kf->seq = k + 1;
  kf->frame = 4 * k;
  kf->epoch = 0;
  kf->t_ns = static_cast<std::int64_t>(k) * 200000000LL;
  kf->T_wc = SE3(SO3(), Vec3(0.3 * static_cast<double>(k), 0.0, 0.0));
  kf->T_wc_odom = kf->T_wc;
  kf->has_predecessor = k > 0;
  kf->T_pred_this = SE3(SO3(), Vec3(0.3, 0.0, 0.0));
  kf->information = Mat6::Identity() * 1e4;
  kf->has_entry = false;
}

}  // namespace

TEST_CASE("CorrectionThread: a full queue refuses the newest, the thread drains it and builds the chain without heap") {
  LoopClosureConfig lc;
  lc.enabled = true;
  lc.queue_capacity = 8;
  lc.max_keyframes = 64;
  CorrectionThread t;
  REQUIRE_OK(t.Init(lc, true, TestCamera()));
  // Not started: nothing consumes, so the ninth keyframe finds no room.
  for (std::uint64_t k = 0; k < 8; ++k) {
    CorrectionKeyframe* kf = t.Claim();
    REQUIRE(kf != nullptr);
    FillKeyframe(k, kf);
    t.Commit();
  }
  CHECK(t.Claim() == nullptr);
  REQUIRE_OK(t.Start(0));
  const std::uint64_t total = 100;  // past max_keyframes: the rest is counted, not added
  std::uint64_t pushed = 8;
  {
    alloc_guard::NoAllocScope guard;
    while (pushed < total) {
      CorrectionKeyframe* kf = t.Claim();
      if (kf == nullptr) continue;
      FillKeyframe(pushed++, kf);
      t.Commit();
    }
    while (t.processed_seq() < total) std::this_thread::yield();
    guard.Close();
    CHECK(guard.Allocations() == 0);
  }
  t.Stop(true);
  CHECK(t.counters().processed.load() == total);
  CHECK(t.graph().num_nodes() == lc.max_keyframes);
  CHECK(t.counters().graph_full.load() == total - lc.max_keyframes);
  CHECK(t.graph().num_edges() == lc.max_keyframes - 1);
  // The chain follows the relative poses from the first node.
  CHECK((t.graph().Pose(63).translation() - Vec3(0.3 * 63, 0.0, 0.0)).norm() < 1e-9);
  CHECK(t.counters().posted.load() == 0);  // no loops, no correction
}

namespace {

// Out along x and back, 0.25 m apart, through a world of random points with random
// descriptors (a few bits flipped per sighting): the way back revisits the way out, so the
// detector accepts loops once the return is 10 s (20 keyframes) past its match.
struct OutAndBack {
  std::vector<Vec3> path, points;
  std::vector<frontend::Descriptor> descriptors;
  std::mt19937 rng{11};

  OutAndBack() {
    for (int k = 0; k <= 60; ++k) path.emplace_back(0.25 * k, 0.0, 0.0);
    for (int k = 60; k >= 0; --k) path.emplace_back(0.25 * k + 0.05, 0.02, 0.0);
    std::uniform_real_distribution<double> x(-4.0, 19.0), y(-2.0, 2.0), z(5.0, 12.0);
    for (int i = 0; i < 2500; ++i) {
      points.emplace_back(x(rng), y(rng), z(rng));
      frontend::Descriptor d;
      for (auto& b : d.bits) b = (static_cast<std::uint64_t>(rng()) << 32) | rng();
      descriptors.push_back(d);
    }
  }
  void Fill(std::uint64_t k, CorrectionKeyframe* kf) {
    kf->seq = k + 1;
    kf->frame = 10 * k;
    kf->epoch = 0;
    kf->t_ns = static_cast<std::int64_t>(k) * 500000000LL;
    kf->T_wc = SE3(SO3(), path[k]);
    kf->T_wc_odom = kf->T_wc;
    kf->has_predecessor = k > 0;
    kf->T_pred_this = SE3(SO3(), k > 0 ? Vec3(path[k] - path[k - 1]) : Vec3::Zero());
    kf->information = Mat6::Identity() * 1e4;
    kf->has_entry = true;
    loop::LoopKeyframe& e = kf->entry;
    const StereoPinhole cam = TestCamera();
    e.id = k;
    e.timestamp_ns = kf->t_ns;
    e.T_wc = kf->T_wc;
    e.num_points = 0;
    for (std::size_t i = 0; i < points.size() && e.num_points < static_cast<int>(loop::kMaxLoopPoints); ++i) {
      const Vec3 p = points[i] - path[k];
      Vec3 uvu;
      if (!cam.Project(p, &uvu).ok() || !cam.InImage(uvu.x(), uvu.y(), 20.0) || !cam.InImage(uvu.z(), uvu.y())) continue;
      const int n = e.num_points++;
      e.points[n] = loop::Point3f{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      e.descriptors[n] = descriptors[i];
      for (int f = 0; f < 12; ++f) {
        const unsigned bit = rng() % 256u;
        e.descriptors[n].bits[bit / 64] ^= std::uint64_t{1} << (bit % 64);
      }
    }
  }
};

// The whole out-and-back queued before the thread starts (a thread that fell behind), then
// drained; the solves it made.
struct Backlog {
  std::uint64_t loops = 0, solves = 0, coalesced = 0;
  CorrectionRecord first;
};
Backlog DrainBacklog(bool deterministic) {
  LoopClosureConfig lc;
  lc.enabled = true;
  lc.queue_capacity = 128;
  lc.max_keyframes = 256;
  lc.min_loops = 5;
  OutAndBack w;
  auto t = std::make_unique<CorrectionThread>();
  REQUIRE_OK(t->Init(lc, deterministic, TestCamera()));
  const std::uint64_t total = w.path.size();
  REQUIRE(total <= lc.queue_capacity);
  for (std::uint64_t k = 0; k < total; ++k) {
    CorrectionKeyframe* kf = t->Claim();
    REQUIRE(kf != nullptr);
    w.Fill(k, kf);
    t->Commit();
  }
  REQUIRE_OK(t->Start(0));
  while (t->processed_seq() < total) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  t->Stop(false);
  Backlog b;
  b.loops = t->counters().loops.load();
  b.solves = t->counters().solves.load();
  b.coalesced = t->counters().coalesced.load();
  if (t->record_count() > 0) b.first = t->records()[0];
  return b;
}

}  // namespace

TEST_CASE("CorrectionThread: GIVEN a backlog of keyframes with loops WHEN the thread drains it THEN real-time mode "
          "solves once, the newest state, and counts the deferred solves, deterministic mode solves where due") {
  const Backlog rt = DrainBacklog(false);
  const Backlog det = DrainBacklog(true);
  // The same keyframes: the same loops either way (the detector does not depend on the mode).
  REQUIRE(rt.loops >= 10);
  CHECK(det.loops == rt.loops);
  // Nothing applies the posted correction (no window), so each mode solves once.
  REQUIRE(rt.solves == 1);
  REQUIRE(det.solves == 1);
  // Real time: at the newest keyframe, over every loop; each earlier due point deferred.
  CHECK(rt.first.frame == 10 * 121);
  CHECK(rt.first.loops == rt.loops);
  CHECK(rt.first.nodes == 122);
  CHECK(rt.coalesced >= 1);
  // Deterministic: at the keyframe that completed the fifth loop, whatever was queued.
  CHECK(det.first.loops == 5);
  CHECK(det.first.frame < rt.first.frame);
  CHECK(det.coalesced == 0);
  CHECK(rt.first.cpu_ms > 0.0);
  CHECK(rt.first.cpu_ms <= rt.first.ms + 1.0);
}

namespace {

// The corridor at 10 Hz: the first revisit (a lap, 52 m at 1 m/s) comes after ~530 frames
// instead of ~1050 at 20 Hz.
AppConfig CorridorConfig(const char* out, std::uint64_t frames) {
  AppConfig c;
  c.board = BoardKind::kSim;
  c.fps = 10.0;
  c.loop.max_frames = frames;
  c.loop.deterministic = true;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 4000;
  c.sim.drop_left = c.sim.drop_right = 0.005;
  c.sim.timestamp_jitter_ns = 20000;
  c.loop_closure.enabled = true;
  c.loop_closure.wait_ms = 60000.0;  // a slow machine waits longer instead of going late
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  return c;
}

// Largest translation difference [m] between the published step and the true step at the
// frames a correction was applied before, and the same for the window's own (map-frame)
// pose, which jumps there by the correction.
void StepsAtCorrections(const App& app, double* published, double* map, int* n) {
  *published = *map = 0.0;
  *n = 0;
  const FrameRecord* r = app.records();
  for (std::size_t i = 1; i < app.record_count(); ++i) {
    if (!r[i].correction_applied || !r[i].has_truth || !r[i - 1].has_truth) continue;
    const SE3 truth = r[i - 1].T_wc_truth.Inverse() * r[i].T_wc_truth;
    const SE3 pub = r[i - 1].T_wc.Inverse() * r[i].T_wc;
    const SE3 win = r[i - 1].T_wc_map.Inverse() * r[i].T_wc_map;
    *published = std::max(*published, (pub.translation() - truth.translation()).norm());
    *map = std::max(*map, (win.translation() - truth.translation()).norm());
    ++*n;
  }
}

}  // namespace

TEST_CASE("GIVEN the corridor with loop_closure WHEN it runs past a lap at 10 Hz THEN corrections apply without a jump, "
          "no heap in either thread, the keyframes improve, and a second run is bit-identical") {
  if (swba::test::kSlowBuild) {
    std::printf("SWBA-SKIP: the first revisit is a lap (~530 frames) away: host only\n");
    return;
  }
  const std::uint64_t frames = 640;  // corrections due at ~580 and ~620
  auto app = std::make_unique<App>();
  CHECK(test::RunApp(*app, CorridorConfig("test_correction_out/a", frames)) == RunEnd::kMaxFrames);
  const CorrectionHealth& h = app->correction_health();
  INFO("corrections " << h.corrections << " loops " << app->correction()->counters().loops.load());
  REQUIRE(h.corrections >= 1);
  CHECK(h.late == 0);
  CHECK(h.late_waits == 0);
  CHECK(h.refused == 0);
  CHECK(h.dropped_full == 0);
  // The allocation guard counts every thread's allocations from Arm to the end of Shutdown
  // (the final solve included).
  CHECK(app->allocations_after_init() == 0);
  CHECK(app->violations_after_init() == 0);
  CHECK(app->estimator_health().reanchors == h.corrections);
  // Every keyframe the window made is a node, once (no re-initialisation in this run).
  CHECK(app->health().reinitialisations == 0);
  CHECK(app->correction()->graph().num_nodes() == app->estimator_health().keyframes);

  double pub = 0.0, map = 0.0;
  int n = 0;
  StepsAtCorrections(*app, &pub, &map, &n);
  INFO("published step error " << pub << " m, map-frame step error " << map << " m at " << n << " corrections");
  CHECK(n == static_cast<int>(h.corrections));
  CHECK(pub < 0.005);     // the odometry step: no jump
  CHECK(map > 4.0 * pub);  // the map frame did move: the check above could fail

  CorrectionFigures f;
  ComputeCorrectionFigures(*app, nullptr, 0, &f);
  INFO("keyframe ATE " << f.keyframes_ate_before_m << " -> " << f.keyframes_ate_after_m << " m over "
                       << f.keyframes << " keyframes, " << f.loops << " loops");
  CHECK(f.keyframes > 200);
  CHECK(f.keyframes_ate_after_m < 0.7 * f.keyframes_ate_before_m);
  FreeCorrectionFigures(&f);

  auto again = std::make_unique<App>();
  CHECK(test::RunApp(*again, CorridorConfig("test_correction_out/b", frames)) == RunEnd::kMaxFrames);
  CHECK(again->correction_health().corrections == h.corrections);
  const std::string ta = ReadFile("test_correction_out/a/trajectory.tum");
  CHECK(!ta.empty());
  CHECK(ta == ReadFile("test_correction_out/b/trajectory.tum"));
  const std::string ka = ReadFile("test_correction_out/a/keyframes_corrected.tum");
  CHECK(ka.size() > 1000);
  CHECK(ka == ReadFile("test_correction_out/b/keyframes_corrected.tum"));
}
