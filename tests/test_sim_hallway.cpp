// The hallway figure-eight (drivers/sim/sim_hallway.cpp): its path closes lap by lap, visits
// the left loop three times and then the right loop once, stays inside the corridors, its
// ground-truth revisits are where the figure-eight puts them, its images are textured
// all along, and the front-end keeps tracking through the turn into the shared corridor.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "drivers/sim/sim_revisits.hpp"
#include "drivers/sim/sim_world.hpp"
#include "estimator/frontend/frontend.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/config.hpp"
#include "firmware_like/app/config_tree.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::drivers;

namespace {

constexpr double kPi = 3.14159265358979323846;
// One lap: the corridor loop's rounded 16 m x 10 m rectangle, 0.8 m corner radius [m = s].
const double kLap = 2.0 * (16 + 10) - 8 * 0.8 + 2 * kPi * 0.8;

StereoRigCalibration SmallCalibration() {  // 188 x 120, the quarter-size rig of test_sim
  StereoRigCalibration c;
  c.width = 188;
  c.height = 120;
  c.fx = c.fy = 458.0 / 4.0;
  c.cx = 367.0 / 4.0;
  c.cy = 248.0 / 4.0;
  return c;
}

// Which part of the figure-eight a centreline position is in.
enum class Part { kShared, kLeft, kRight };
Part PartOf(const Eigen::Vector3d& p) {
  if (p.x() < -1.5) return Part::kLeft;
  if (p.x() > 1.5) return Part::kRight;
  return Part::kShared;
}

// At least `clear` [m] from every wall: inside the outer walls (x = +-11, y = -1, 17) and
// outside both blocks (x = -9..-1 and 1..9, y = 1..15).
bool InsideCorridors(const Eigen::Vector3d& p, double clear) {
  if (std::fabs(p.x()) > 11 - clear || p.y() < -1 + clear || p.y() > 17 - clear) return false;
  const bool in_block_rows = p.y() > 1 - clear && p.y() < 15 + clear;
  const double ax = std::fabs(p.x());
  return !(in_block_rows && ax > 1 - clear && ax < 9 + clear);
}

// Mean absolute difference of horizontal and of vertical neighbours [grey levels].
double MeanGradient(const std::vector<std::uint8_t>& im, int w, int h) {
  double sum = 0.0;
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const int c = im[static_cast<std::size_t>(y * w + x)];
      sum += std::abs(c - im[static_cast<std::size_t>(y * w + x + 1)]) +
             std::abs(c - im[static_cast<std::size_t>((y + 1) * w + x)]);
    }
  }
  return sum / (2.0 * (w - 1) * (h - 1));
}

}  // namespace

TEST_CASE("sim hallway: GIVEN the config name hallway WHEN parsed THEN it is the hallway scenario") {
  auto tree = std::make_unique<app::ConfigTree>();
  REQUIRE_OK(tree->LoadFromString("%YAML:1.0\nboard: sim\nsim:\n  scenario: hallway\n"));
  app::AppConfig c;
  app::ConfigError err;
  REQUIRE_OK(app::ParseConfig(*tree, &c, &err));
  CHECK(static_cast<SimScenario>(c.sim.scenario) == SimScenario::kHallway);
  CHECK(std::string(SimScenarioName(SimScenario::kHallway)) == "hallway");
}

TEST_CASE("sim hallway: GIVEN the tour WHEN driven THEN three left laps close, then one right lap") {
  SimWorld world;
  REQUIRE_OK(world.Build(SimScenario::kHallway, 1, SmallCalibration()));
  CHECK(world.DurationS() == Approx(4 * kLap));  // 1 m/s: a lap as long as the corridor's
  const RigPose start = world.PoseAt(0.0);
  CHECK(start.position_w.head<2>().isApprox(Eigen::Vector2d(0.0, 0.8)));
  for (int lap = 1; lap <= 4; ++lap) {  // back at the start after every lap, the right one too
    INFO("lap " << lap);
    const RigPose p = world.PoseAt(lap * kLap);
    CHECK((p.position_w - start.position_w).head<2>().norm() < 1e-9);
    CHECK(std::fabs(p.position_w.z() - start.position_w.z()) < 0.05);     // the 2 cm bob
    CHECK(p.rotation_wc.angularDistance(start.rotation_wc) < 0.15);       // the small sways
  }
  // Sampled at 20 Hz: which loop, entries into each, inside the corridors, smooth steps.
  const double dt = 0.05;
  int left_entries = 0, right_entries = 0;
  double first_right_t = -1.0, last_left_t = -1.0;
  Part prev = Part::kShared;
  double max_step_m = 0.0, min_step_m = 1e9, max_turn_rad = 0.0;
  RigPose last = start;
  for (double t = dt; t < 4 * kLap; t += dt) {
    const RigPose p = world.PoseAt(t);
    const Part part = PartOf(p.position_w);
    if (part == Part::kLeft) last_left_t = t;
    if (part == Part::kRight && first_right_t < 0) first_right_t = t;
    if (part != prev && part == Part::kLeft) ++left_entries;
    if (part != prev && part == Part::kRight) ++right_entries;
    prev = part;
    CHECK(InsideCorridors(p.position_w, 0.5));
    const double step = (p.position_w - last.position_w).head<2>().norm();
    max_step_m = std::fmax(max_step_m, step);
    min_step_m = std::fmin(min_step_m, step);
    max_turn_rad = std::fmax(max_turn_rad, p.rotation_wc.angularDistance(last.rotation_wc));
    last = p;
  }
  CHECK(left_entries == 3);
  CHECK(right_entries == 1);
  CHECK(last_left_t < 3 * kLap);  // every left lap before the right one
  CHECK(first_right_t > 3 * kLap);
  CHECK(min_step_m > 0.99 * dt);  // 1 m/s all along, no jump at a lap boundary
  CHECK(max_step_m < 1.01 * dt);
  CHECK(max_turn_rad < 0.1);      // 0.8 m turns at 1 m/s: 1.25 rad/s, plus the sways
}

TEST_CASE("sim hallway: GIVEN the tour's true poses WHEN revisits are listed THEN they follow the figure-eight") {
  SimWorld world;
  REQUIRE_OK(world.Build(SimScenario::kHallway, 1, SmallCalibration()));
  // 20 Hz on the host; 5 Hz (gap 25 frames, the same 5 s) on the slow builds.
  const double rate = swba::test::kSlowBuild ? 5.0 : 20.0;
  const std::size_t frames_per_lap = static_cast<std::size_t>(kLap * rate);
  std::vector<RigPose> poses;
  for (std::size_t i = 0; i < 4 * frames_per_lap; ++i) poses.push_back(world.PoseAt(static_cast<double>(i) / rate));
  RevisitCriteria criteria;
  criteria.min_gap_frames = static_cast<std::size_t>(5.0 * rate);
  std::vector<RevisitEvent> events(8 * poses.size());
  const RevisitResult r = FindRevisits(poses.data(), poses.size(), criteria, events.data(), events.size());
  REQUIRE(r.overflow == 0);
  std::vector<int> per_frame(poses.size(), 0);
  for (std::size_t k = 0; k < r.events; ++k) {
    const RevisitEvent& e = events[k];
    REQUIRE(e.query_frame >= e.match_frame + criteria.min_gap_frames);
    CHECK(e.distance_m < criteria.max_distance_m);
    CHECK(e.angle_rad < criteria.max_angle_rad);
    ++per_frame[e.query_frame];
  }
  std::size_t first_lap = 0, later_left = 0, right_queries = 0, right_off_shared = 0, right_fewer = 0,
              right_more = 0;
  for (std::size_t j = 0; j < poses.size(); ++j) {
    if (per_frame[j] == 0) continue;
    const std::size_t lap = j / frames_per_lap;
    if (lap == 0) ++first_lap;
    else if (lap < 3) ++later_left;
    else {
      ++right_queries;
      if (std::fabs(poses[j].position_w.x()) > 0.5) ++right_off_shared;
      if (per_frame[j] < 3) ++right_fewer;  // the same place on each of the three left laps
      if (per_frame[j] > 3) ++right_more;   // and, at the very end, the right lap's own start
    }
  }
  // Lap 1 only closes on itself at its very end (back at the start, within 0.5 m).
  CHECK(first_lap < static_cast<std::size_t>(0.6 * rate));
  // Laps 2 and 3 revisit nearly everywhere; the right lap only in the shared corridor
  // (14.4 m of straight at 1 m/s: 288 frames at 20 Hz), there against all three left laps.
  CHECK(later_left > static_cast<std::size_t>(0.95 * 2 * frames_per_lap));
  CHECK(right_queries > static_cast<std::size_t>(14.0 * rate));
  CHECK(right_queries < static_cast<std::size_t>(17.0 * rate));
  CHECK(right_off_shared == 0);
  CHECK(right_fewer <= 4);  // at most two frames at either end of the shared corridor
}

TEST_CASE("sim hallway: GIVEN the path WHEN rendered THEN every view is textured") {
  SimWorld world, corridor;
  REQUIRE_OK(world.Build(SimScenario::kHallway, 1, SmallCalibration()));
  const int w = 188, h = 120;
  std::vector<std::uint8_t> im(static_cast<std::size_t>(w * h));
  MutableImageView view{im.data(), w, h, w};
  const double step_s = swba::test::kEmulated ? 10.0 : 1.0;
  double min_gradient = 1e9;
  for (double t = 0.0; t < world.DurationS(); t += step_s) {
    world.Render(world.PoseAt(t), 0, 0, view);
    min_gradient = std::fmin(min_gradient, MeanGradient(im, w, h));
  }
  // A flat or blank view has a mean gradient below 1 grey level (the textureless
  // corridor's blank stretch: 0.3); the hallway's walls give several everywhere.
  REQUIRE_OK(corridor.Build(SimScenario::kTextureless, 1, SmallCalibration()));
  corridor.Render(corridor.PoseAt(30.0), 0, 0, view);
  const double blank = MeanGradient(im, w, h);
  INFO("hallway min " << min_gradient << ", blank " << blank);
  CHECK(blank < 1.0);
  CHECK(min_gradient > 4.0);
}

TEST_CASE("sim hallway: GIVEN the turn into the shared corridor WHEN tracked THEN the front-end keeps its tracks") {
  // The full-size rig through the end of the third left lap: the cross corridor, the turn
  // into the shared corridor at the junction, and up it (4 s, 80 frames at 20 Hz).
  const StereoRigCalibration cal;  // 752 x 480
  SimWorld world;
  REQUIRE_OK(world.Build(SimScenario::kHallway, 1, cal));
  auto fe = std::make_unique<frontend::StereoFrontend>();
  REQUIRE_OK(fe->Init(app::CalibrationOfSimRig(cal.fx, cal.fy, cal.cx, cal.cy, cal.baseline_m, cal.width,
                                               cal.height, 20.0)));
  std::vector<std::uint8_t> left(static_cast<std::size_t>(cal.width * cal.height)), right(left.size());
  MutableImageView lv{left.data(), cal.width, cal.height, cal.width};
  MutableImageView rv{right.data(), cal.width, cal.height, cal.width};
  auto obs = std::make_unique<FrameObservations>();
  const int frames = static_cast<int>(swba::test::Frames(80, 40, 12));
  const double t0 = 3 * kLap - 2.0;
  int min_tracked = 1 << 20, min_stereo = 1 << 20;
  for (int k = 0; k < frames; ++k) {
    const double t = t0 + 0.05 * k;
    const RigPose pose = world.PoseAt(t);
    world.Render(pose, 2, static_cast<std::uint64_t>(2 * k), lv);
    world.Render(world.RightPose(pose), 2, static_cast<std::uint64_t>(2 * k + 1), rv);
    REQUIRE_OK(fe->ProcessFrame(lv.View(), rv.View(), static_cast<std::int64_t>(t * 1e9), obs.get()));
    if (k == 0) continue;  // the first frame only detects
    min_tracked = std::min(min_tracked, fe->health().last.tracked);
    min_stereo = std::min(min_stereo, fe->health().last.stereo);
  }
  INFO("min tracked " << min_tracked << ", min stereo " << min_stereo);
  CHECK(min_tracked >= 100);
  CHECK(min_stereo >= 100);
}
