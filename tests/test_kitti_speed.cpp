// The loop on real driving played at speed: KITTI seq 1 (1.2 m per recorded frame at 10 Hz)
// through swba_replay's path (RunApplication, board replay, deterministic) at every 2nd and
// every 3rd recorded pair (2.4 and 3.6 m per frame, 200 and 300 ms apart) and as a palindrome
// (forward and back over the same frames), in both window modes, and the EuRoC micro clip's
// palindrome: the short form of the targets of docs/frontend.md, "Measured at speed" and
// "Anchored refinement" (make stress runs the whole matrix).
// Skipped without ../shared/data (SWBA-SKIP), under emulation and the sanitizers (seconds on
// the host, minutes there; the same code runs in their other tests).
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "firmware_like/app/run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

struct Figures {
  RunFigures run;
  std::uint64_t degraded = 0, reinitialisations = 0;
};

// Returns false (after printing SWBA-SKIP) when the test cannot run on this build or host.
bool CanRun(const std::string& root, const char* marker = "/calib.txt") {
  if (test::kSlowBuild) {
    std::printf(
        "SWBA-SKIP: KITTI replays run on the host build only (emulated or sanitized build)\n");
    return false;
  }
  if (!test::PathExists(root + marker)) {
    std::printf(
        "SWBA-SKIP: real data not found at %s (clone ../shared beside the checkout or set "
        "SWBA_DATA_DIR)\n",
        root.c_str());
    return false;
  }
  return true;
}

// What swba_replay --kitti ROOT --deterministic [--stride K] [--palindrome] [--mode M] runs
// (kitti false: --euroc ROOT).
Figures Replay(const std::string& root, std::uint32_t stride, int order, WindowMode mode,
               const char* out, std::uint64_t* frontend_motion_frames = nullptr, bool kitti = true) {
  AppConfig c;
  c.board = BoardKind::kReplay;
  c.replay.kitti = kitti;
  std::snprintf(c.replay.root, sizeof(c.replay.root), "%s", root.c_str());
  c.replay.stride = stride;
  c.replay.order = order;
  if (kitti) {
    c.fps = 10.0;
    c.width = 1226;
    c.height = 370;
    c.window.max_depth_m = 120.0;
  }
  c.window.mode = mode;
  c.loop.deterministic = true;
  c.loop.drop_late_frames = false;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  auto app = std::make_unique<App>();
  Figures f;
  REQUIRE(RunApplication(app.get(), c, "test_kitti_speed", &f.run) == 0);
  f.degraded = app->health().degraded;
  f.reinitialisations = app->health().reinitialisations;
  if (frontend_motion_frames != nullptr) {
    *frontend_motion_frames = app->estimator().health().frontend_motion_frames;
  }
  CHECK(f.run.allocs_after_init == 0u);
  CHECK(f.reinitialisations == 0u);
  return f;
}

const char* ModeName(WindowMode m) { return m == WindowMode::kFixed ? "fixed" : "marginalize"; }

}  // namespace

TEST_CASE("KITTI at 2.4 m per frame (stride 2): drift <= 1.5 %, no scale bias, both window modes") {
  const std::string root = test::DataDir() + "/kitti_seq1";
  if (!CanRun(root)) return;
  for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    const Figures f = Replay(
        root, 2, 0, mode, (std::string("test_kitti_speed_out/stride2_") + ModeName(mode)).c_str());
    INFO(ModeName(mode) << ": drift " << f.run.drift_pct << " %, step ratio mean "
                        << f.run.step_ratio_mean << ", degraded " << f.degraded);
    CHECK(f.run.frames == 26u);
    CHECK(f.run.drift_pct <= 1.5);
    CHECK(std::fabs(f.run.step_ratio_mean - 1.0) < 0.02);
    CHECK(f.degraded <= 2u);
  }
}

TEST_CASE("KITTI at 3.6 m per frame (stride 3): drift <= 2.5 %, no scale bias, both window modes") {
  const std::string root = test::DataDir() + "/kitti_seq1";
  if (!CanRun(root)) return;
  for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    const Figures f = Replay(
        root, 3, 0, mode, (std::string("test_kitti_speed_out/stride3_") + ModeName(mode)).c_str());
    INFO(ModeName(mode) << ": drift " << f.run.drift_pct << " %, step ratio mean "
                        << f.run.step_ratio_mean << ", degraded " << f.degraded);
    CHECK(f.run.frames == 17u);
    CHECK(f.run.drift_pct <= 2.5);
    CHECK(std::fabs(f.run.step_ratio_mean - 1.0) < 0.02);
    CHECK(f.degraded <= 2u);
  }
}

TEST_CASE(
    "KITTI forward and back (palindrome): the estimate returns to within 0.5 % of its path, both "
    "window modes") {
  const std::string root = test::DataDir() + "/kitti_seq1";
  if (!CanRun(root)) return;
  for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    const Figures f =
        Replay(root, 1, 2, mode,
               (std::string("test_kitti_speed_out/palindrome_") + ModeName(mode)).c_str());
    INFO(ModeName(mode) << ": closure " << f.run.closure_pct << " %, drift " << f.run.drift_pct
                        << " %, degraded " << f.degraded);
    CHECK(f.run.frames == 101u);
    CHECK(f.run.closure_pct <= 0.5);
    CHECK(f.degraded <= 2u);
  }
}

TEST_CASE(
    "KITTI reversing at 6 and 7.2 m per frame (stride 5 and 6 palindromes): the reversal is "
    "tracked from the front-end's motion, closure <= 0.5 %, no degraded frame") {
  // The prediction at the turning pair is 12-14 m off. Tracked from it, the stride-6 pose
  // found 47 inliers and the motion gate flagged it (closure 0.80 %, one degraded frame); the
  // front-end's own RANSAC motion of that pair tracks it. At stride 5 that retry tracks the
  // pair, and the keyframe's motion factor, centred on the refuted prediction, held the step
  // to 0.57 of its length in the window solve (closure 11 %): such a keyframe has none.
  const std::string root = test::DataDir() + "/kitti_seq1";
  if (!CanRun(root)) return;
  for (std::uint32_t stride : {5u, 6u}) {
    for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
      std::uint64_t from_frontend = 0;
      const Figures f = Replay(root, stride, 2, mode,
                               (std::string("test_kitti_speed_out/stride") +
                                std::to_string(stride) + "_palindrome_" + ModeName(mode))
                                   .c_str(),
                               &from_frontend);
      INFO("stride " << stride << ", " << ModeName(mode) << ": closure " << f.run.closure_pct
                     << " %, drift " << f.run.drift_pct << " %, degraded " << f.degraded
                     << ", from the front-end's motion " << from_frontend);
      CHECK(f.run.frames == (stride == 5u ? 21u : 17u));
      CHECK(f.run.closure_pct <= 0.5);
      CHECK(f.degraded == 0u);
      CHECK(from_frontend >= 1u);
    }
  }
}

TEST_CASE(
    "EuRoC micro forward and back (palindrome), the camera nearly still: the estimate returns to "
    "within 0.5 % of its path, both window modes") {
  // 95 pairs over 2 mm of motion: every track lives the whole clip, so without the anchored
  // refinement its frame-to-frame LK errors added up and the way back saw its landmarks
  // 0.03 px off (closure 1.0 % / 0.85 %, docs/frontend.md, "Anchored refinement").
  const std::string root = test::DataDir() + "/euroc_v101_micro";
  if (!CanRun(root, "/mav0/cam0/sensor.yaml")) return;
  for (WindowMode mode : {WindowMode::kMarginalize, WindowMode::kFixed}) {
    const Figures f =
        Replay(root, 1, 2, mode,
               (std::string("test_kitti_speed_out/euroc_palindrome_") + ModeName(mode)).c_str(),
               nullptr, false);
    INFO(ModeName(mode) << ": closure " << f.run.closure_pct << " %, ATE " << f.run.ate_rmse_m
                        << " m, degraded " << f.degraded);
    CHECK(f.run.frames == 189u);
    CHECK(f.run.closure_pct <= 0.5);
    CHECK(f.run.ate_rmse_m <= 0.01);
    CHECK(f.degraded == 0u);
  }
}
