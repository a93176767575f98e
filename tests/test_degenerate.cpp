// Degenerate motion and scenes on the simulated rig (GIVEN/WHEN/THEN): the whole loop (App,
// board sim, deterministic) through standing still, pure rotation, a fast 180-degree spin,
// a scene that leaves the view, a textureless stretch, black and saturated frames and a
// texture-rich scene that exhausts the landmark pool. Each case asserts that every
// published pose and the estimator's keyframes stay finite, that the quality flag says
// degraded where tracking is impossible and says good again within a stated number of
// frames, the accuracy each case allows, and zero heap allocations after Init.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <algorithm>

#include "drivers/sim/sim_rig.hpp"
#include "firmware_like/app/app.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

// Under qemu (make test-arm) a rendered frame takes ~1 s: the sequences are shortened
// there (the loop still runs every stage), and the accuracy bounds that need the full
// stretch are checked on the host only.
using swba::test::Frames;
using swba::test::kEmulated;

// Frames from the end of an impossible stretch to the first good pose. Measured on the
// host: leave_view 0 (good at the first frame whose view is below 20 degrees of elevation,
// after 2 re-initialisations in the sky), textureless 0 (good at the first frame turned
// back down the corridor), an uninformative frame 1 (the next frame is good); the bound
// leaves room for a re-initialisation (loop.reinit_after_degraded = 20) and one keyframe.
constexpr std::size_t kMaxRecoveryFrames = 30;

AppConfig Degenerate(const char* scenario, const char* out, std::uint64_t frames) {
  AppConfig c;
  c.board = BoardKind::kSim;
  static const char* const kNames[] = {"corridor_loop", "outdoor_drive", "aggressive_rotation", "pure_rotation",
                                       "textureless",   "standing_still", "leave_view",         "spin_180",
                                       "texture_rich"};
  c.sim.scenario = -1;
  for (int i = 0; i < 9; ++i) {
    if (std::string(kNames[i]) == scenario) c.sim.scenario = i;
  }
  REQUIRE(c.sim.scenario >= 0);
  REQUIRE(std::string(drivers::SimScenarioName(static_cast<drivers::SimScenario>(c.sim.scenario))) == scenario);
  c.loop.max_frames = frames;
  c.loop.deterministic = true;  // iteration caps only: the same frames on every machine
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 4000;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "test_degenerate_out/%s", out);
  return c;
}

std::unique_ptr<App> RunLoop(const AppConfig& c) {
  auto app = std::make_unique<App>();
  ConfigError err;
  const Status s = app->Init(c, &err);
  INFO(err.text);
  REQUIRE_OK(s);
  REQUIRE_OK(app->Arm());
  const RunEnd end = app->Run();  // no test macro while the heap is forbidden (a reporter allocates)
  REQUIRE_OK(app->Shutdown());
  CHECK(end == RunEnd::kMaxFrames);
  CHECK(app->allocations_after_init() == 0);
  CHECK(app->violations_after_init() == 0);
  CHECK(app->health().frames == c.loop.max_frames);
  return app;
}

// Every published pose and every keyframe pose of the estimator is finite.
bool AllFinite(const App& app) {
  for (std::size_t i = 0; i < app.record_count(); ++i) {
    if (!app.records()[i].T_wc.Matrix().allFinite()) return false;
  }
  const SlidingWindowEstimator& est = app.estimator();
  for (std::uint32_t k = 0; k < est.num_keyframes(); ++k) {
    if (!est.KeyframePose(k).Matrix().allFinite()) return false;
  }
  return true;
}

double PositionError(const FrameRecord& r) { return (r.T_wc.translation() - r.T_wc_truth.translation()).norm(); }
double RotationError(const FrameRecord& r) {
  return (r.T_wc.rotation().Inverse() * r.T_wc_truth.rotation()).Log().norm();  // [rad]
}
double MaxPositionError(const App& app, std::size_t from = 0) {
  double e = 0.0;
  for (std::size_t i = from; i < app.record_count(); ++i) e = std::max(e, PositionError(app.records()[i]));
  return e;
}
double MaxRotationError(const App& app, std::size_t from = 0) {
  double e = 0.0;
  for (std::size_t i = from; i < app.record_count(); ++i) e = std::max(e, RotationError(app.records()[i]));
  return e;
}
std::size_t Count(const App& app, FrameQuality q) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < app.record_count(); ++i) n += app.records()[i].quality == q ? 1u : 0u;
  return n;
}
// Index of the first good frame at or after `from` (record_count() when none).
std::size_t FirstGood(const App& app, std::size_t from) {
  for (std::size_t i = from; i < app.record_count(); ++i) {
    if (app.records()[i].quality == FrameQuality::kGood) return i;
  }
  return app.record_count();
}
// Elevation of the true optical axis above the horizon [rad] (world z is up).
double TrueElevation(const FrameRecord& r) {
  return std::asin(std::clamp(r.T_wc_truth.rotation().Matrix()(2, 2), -1.0, 1.0));
}

}  // namespace

TEST_CASE("GIVEN the rig standing still for a minute WHEN the loop runs THEN the pose does not drift") {
  // 1200 frames = 60 s at 20 Hz, with sensor noise so that no two images are the same.
  AppConfig c = Degenerate("standing_still", "still", Frames(1200, 100, 30));
  c.sim.noise_amplitude = 3;
  const auto app = RunLoop(c);
  INFO("max position error " << MaxPositionError(*app) << " m, rotation " << MaxRotationError(*app) << " rad");
  CHECK(AllFinite(*app));
  CHECK(Count(*app, FrameQuality::kDegraded) == 0);
  CHECK(MaxPositionError(*app) < 0.02);   // [m] over the whole minute
  CHECK(MaxRotationError(*app) < 0.005);  // [rad]
  // No motion, no parallax: the window does not fill with new keyframes every frame.
  CHECK(app->estimator_health().keyframes < c.loop.max_frames / 4);
}

TEST_CASE("GIVEN pure rotation about the camera centre WHEN the loop runs THEN it stays consistent") {
  const auto app = RunLoop(Degenerate("pure_rotation", "pure_rotation", Frames(300, 30)));
  INFO("max position error " << MaxPositionError(*app) << " m, rotation " << MaxRotationError(*app) << " rad");
  CHECK(AllFinite(*app));
  CHECK(Count(*app, FrameQuality::kDegraded) == 0);
  CHECK(MaxPositionError(*app) < 0.05);  // [m]: the centre does not move, no scale to lose
  CHECK(MaxRotationError(*app) < 0.02);  // [rad]
}

TEST_CASE("GIVEN a fast 180-degree spin in place and back WHEN the loop runs THEN it stays consistent") {
  // Spins at 2-4 s and 7-9 s (peak 2.47 rad/s, 56 px per frame); 240 frames include both.
  const auto app = RunLoop(Degenerate("spin_180", "spin", Frames(240, 30)));
  INFO("max position error " << MaxPositionError(*app) << " m, rotation " << MaxRotationError(*app)
                             << " rad, degraded " << Count(*app, FrameQuality::kDegraded));
  CHECK(AllFinite(*app));
  if (!kEmulated) {
    const FrameRecord& mid = app->records()[110];  // 5.5 s: turned round
    CHECK(std::fabs((mid.T_wc_truth.rotation().Inverse() * app->records()[0].T_wc_truth.rotation()).Log().norm() -
                    3.14159265) < 0.01);
  }
  CHECK(Count(*app, FrameQuality::kDegraded) <= 2);
  CHECK(MaxPositionError(*app) < 0.10);  // [m]
  CHECK(MaxRotationError(*app) < 0.05);  // [rad]
}

TEST_CASE("GIVEN the view turning to the empty sky and back WHEN the loop runs THEN it is degraded there and tracks again after") {
  if (swba::test::kSlowBuild) {
    std::printf("SWBA-SKIP: the sky stretch is 100 frames in; too long under emulation and the sanitizers (runs on the host)\n");
    return;
  }
  const auto app = RunLoop(Degenerate("leave_view", "leave_view", 300));
  CHECK(AllFinite(*app));
  // Above 70 degrees of elevation only sky is in the image (the courtyard walls end 14
  // degrees above the horizon, the image's half-diagonal is 44 degrees): nothing is good.
  const double sky = 70.0 * 3.14159265358979 / 180.0, back = 20.0 * 3.14159265358979 / 180.0;
  std::size_t sky_frames = 0, good_in_sky = 0, last_sky = 0;
  for (std::size_t i = 0; i < app->record_count(); ++i) {
    const FrameRecord& r = app->records()[i];
    if (TrueElevation(r) > sky) {
      ++sky_frames;
      good_in_sky += r.quality == FrameQuality::kGood ? 1u : 0u;
      last_sky = i;
    }
  }
  std::size_t view_back = last_sky;
  while (view_back < app->record_count() && TrueElevation(app->records()[view_back]) > back) ++view_back;
  const std::size_t good = FirstGood(*app, view_back);
  INFO("sky frames " << sky_frames << " (last " << last_sky << "), view back at " << view_back << ", good again at "
                     << good << ", re-initialisations " << app->health().reinitialisations);
  CHECK(sky_frames > 60);
  CHECK(good_in_sky == 0);
  CHECK(app->health().degraded >= sky_frames);
  CHECK(good - view_back <= kMaxRecoveryFrames);
  // After the return tracking stays good to the end.
  CHECK(Count(*app, FrameQuality::kDegraded) + Count(*app, FrameQuality::kInitial) <= good + 1);
}

TEST_CASE("GIVEN a textureless stretch WHEN the rig crosses it THEN it is degraded there and tracks again after") {
  if (swba::test::kSlowBuild) {
    std::printf("SWBA-SKIP: the blank stretch is 20 s long; too long under emulation and the sanitizers (runs on the host)\n");
    return;
  }
  // Start 15 s into the scenario (x = 16.5 m; kidnapping at frame 0 offsets the whole run
  // and its ground truth): the blank walls span x = 20 .. 40 m, crossed at 1 m/s.
  AppConfig c = Degenerate("textureless", "textureless", 520);
  c.sim.kidnap_at_frame = 0;
  c.sim.kidnap_jump_s = 15.0;
  const auto app = RunLoop(c);
  CHECK(AllFinite(*app));
  std::size_t inside = 0, good_inside = 0, exit_at = 0;
  for (std::size_t i = 0; i < app->record_count(); ++i) {
    const FrameRecord& r = app->records()[i];
    const double x = r.T_wc_truth.translation().x();
    if (x > 25.0 && x < 36.0) {  // facing the blank side wall (from x = 24 m), a metre in
      ++inside;
      good_inside += r.quality == FrameQuality::kGood ? 1u : 0u;
    }
    if (x < 38.0) exit_at = i;  // turned back down the corridor, the textured end in view
  }
  const std::size_t good = FirstGood(*app, exit_at);
  INFO("inside " << inside << ", good inside " << good_inside << ", exit at " << exit_at << ", good again at " << good);
  CHECK(inside > 150);
  CHECK(good_inside == 0);
  CHECK(good - exit_at <= kMaxRecoveryFrames);
}

TEST_CASE("GIVEN black and saturated frames WHEN the loop runs THEN those frames are degraded, the tracks survive and the next frame is good") {
  AppConfig c = Degenerate("corridor_loop", "black_saturated", Frames(400, 40));
  c.sim.black_frame = 0.15;      // one side all black on 15% of the frames
  c.sim.saturated_frame = 0.15;  // one side all white on 15%
  const auto app = RunLoop(c);
  const LoopHealth& h = app->health();
  const auto& rig = static_cast<const drivers::SimStereoCamera&>(app->board().camera());
  const drivers::SimFaultCounters injected = rig.InjectedFaults();
  INFO("uninformative " << h.uninformative << " injected black " << injected.black << " saturated "
                        << injected.saturated << " degraded " << h.degraded << " max error "
                        << MaxPositionError(*app) << " m");
  CHECK(AllFinite(*app));
  CHECK(h.frontend_errors == 0);
  CHECK(h.uninformative > 0);
  // Every injected image was seen (the last exposures may still be in flight at the end).
  CHECK(h.uninformative <= injected.black + injected.saturated);
  CHECK(h.uninformative + 2 >= injected.black + injected.saturated);
  CHECK(app->frontend_health().totals.uninformative == h.uninformative);
  CHECK(app->frontend_health().totals.resets == 0);  // no track was dropped for them
  CHECK(app->estimator_health().skipped_frames == h.uninformative);
  // Exactly the uninformative frames are degraded, and the frame after each is good again
  // (a recovery bound of 1 frame): it was tracked against the last good one.
  CHECK(h.degraded == h.uninformative);
  CHECK(h.reinitialisations == 0);
  CHECK(MaxPositionError(*app) < 0.20);  // [m] over 20 m of corridor (1%)
}

TEST_CASE("GIVEN a texture-rich scene WHEN the landmark pool runs full THEN landmarks are evicted and the estimate stays accurate") {
  const auto app = RunLoop(Degenerate("texture_rich", "texture_rich", Frames(200, 30)));
  const WindowHealth& w = app->estimator_health();
  INFO("evicted " << w.landmarks_evicted << " created " << w.landmarks_created << " pool "
                  << app->estimator().num_landmarks() << " max error " << MaxPositionError(*app) << " m, "
                  << MaxRotationError(*app) << " rad");
  CHECK(AllFinite(*app));
  CHECK(app->estimator().num_landmarks() <= app->config().window.max_landmarks);
  CHECK(Count(*app, FrameQuality::kDegraded) == 0);
  if (!kEmulated) CHECK(w.landmarks_evicted > 200);  // the pool is full after ~100 frames
  // 200 frames at 1.5 m/s: 15 m; within 1% of the path.
  CHECK(MaxPositionError(*app) < 0.15);
  CHECK(MaxRotationError(*app) < 0.02);
}
