// Determinism: the same input and config give byte-identical output on the same
// build. The sim rig with a fixed fault seed, run twice; a different fault seed must differ
// (otherwise the comparison could not fail); EuRoC and KITTI replays, run twice. All in
// loop.deterministic mode: no wall-clock deadline inside the solver and no processing time
// charged to the virtual clocks, so the machine's speed cannot leak into the output.
#include <catch2/catch.hpp>

#include <cstdio>
#include <memory>
#include <string>

#include "firmware_like/app/app.hpp"
#include "app_run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {

using swba::test::Frames;

struct RunOutput {
  std::string trajectory;
  LoopHealth health;
};

AppConfig BaseConfig(const char* out, std::uint64_t frames) {
  AppConfig c;
  c.loop.max_frames = frames;
  c.loop.deterministic = true;
  c.loop.health_period_s = 0.0;
  c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 4000;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", out);
  return c;
}

RunOutput RunOnce(const AppConfig& c) {
  auto app = std::make_unique<App>();
  test::RunApp(*app, c);
  RunOutput r;
  r.trajectory = swba::test::ReadFile(std::string(c.output.directory) + "/trajectory.tum");
  r.health = app->health();
  CHECK(app->allocations_after_init() == 0);
  return r;
}

AppConfig FaultySim(const char* out, std::uint64_t fault_seed) {
  AppConfig c = BaseConfig(out, Frames(600, 30, 16));
  c.board = BoardKind::kSim;
  c.sim.fault_seed = fault_seed;
  c.sim.drop_left = 0.02;
  c.sim.drop_right = 0.02;
  c.sim.missed_pulse = 0.01;
  c.sim.black_frame = 0.01;
  c.sim.timestamp_jitter_ns = 200000;
  return c;
}

void RequireSameRun(const RunOutput& a, const RunOutput& b) {
  CHECK(a.trajectory.size() > 1000);
  CHECK(a.trajectory == b.trajectory);
  CHECK(a.health.frames == b.health.frames);
  CHECK(a.health.degraded == b.health.degraded);
  CHECK(a.health.dropped_late == b.health.dropped_late);
}

}  // namespace

TEST_CASE("GIVEN the sim rig with injected faults and one seed WHEN run twice THEN the trajectories are byte-identical, and another seed differs") {
  const RunOutput a = RunOnce(FaultySim("test_det_out/sim_a", 42));
  const RunOutput b = RunOnce(FaultySim("test_det_out/sim_b", 42));
  RequireSameRun(a, b);
  const RunOutput other = RunOnce(FaultySim("test_det_out/sim_c", 43));
  CHECK(other.trajectory != a.trajectory);
}

TEST_CASE("GIVEN a dataset WHEN replayed twice THEN the trajectories are byte-identical") {
  struct Case {
    const char* name;
    const char* dir;
    const char* probe;
    bool kitti;
  };
  const Case cases[] = {{"euroc", "euroc_v101_micro", "/mav0/cam0/data.csv", false},
                        {"kitti", "kitti_seq1", "/calib.txt", true}};
  for (const Case& k : cases) {
    const std::string root = swba::test::DataDir() + "/" + k.dir;
    SWBA_REQUIRE_DATA(root + k.probe);
    INFO(k.name);
    auto config = [&](const char* out) {
      AppConfig c = BaseConfig(out, Frames(0, 0, 12));
      c.board = BoardKind::kReplay;
      c.replay.kitti = k.kitti;
      std::snprintf(c.replay.root, sizeof(c.replay.root), "%s", root.c_str());
      return c;
    };
    const std::string a_dir = std::string("test_det_out/") + k.name + "_a";
    const std::string b_dir = std::string("test_det_out/") + k.name + "_b";
    RequireSameRun(RunOnce(config(a_dir.c_str())), RunOnce(config(b_dir.c_str())));
  }
}
