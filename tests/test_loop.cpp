// The loop detector (estimator/loop): precision and recall on the simulated corridor loop,
// the eviction policy and its counter, no heap after Init, bad input answered by a Status.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <set>
#include <vector>

#include "common/alloc_guard.hpp"
#include "drivers/sim/sim_world.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/loop/keyframe_builder.hpp"
#include "estimator/loop/loop_detector.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using loop::LoopConfig;
using loop::LoopConstraint;
using loop::LoopDetector;
using loop::LoopKeyframe;

namespace {

constexpr double kPi = 3.14159265358979323846;

StereoPinhole SimCamera() {
  StereoPinhole c;
  c.fx = c.fy = 458.0;
  c.cx = 367.0;
  c.cy = 248.0;
  c.baseline = 0.11;
  c.width = 752;
  c.height = 480;
  return c;
}

StereoCalibration SimCalibration() {
  const StereoPinhole m = SimCamera();
  StereoCalibration c;
  c.rectified = true;
  PinholeCamera pin;
  pin.fx = m.fx;
  pin.fy = m.fy;
  pin.cx = m.cx;
  pin.cy = m.cy;
  pin.width = m.width;
  pin.height = m.height;
  c.left = c.right = pin;
  c.T_right_left = SE3(SO3(), Vec3(-m.baseline, 0.0, 0.0));
  c.rate_hz = 20.0;
  return c;
}

SE3 FromRig(const drivers::RigPose& p) { return SE3(SO3::FromQuaternion(p.rotation_wc), p.position_w); }
double AngleDeg(const SO3& r) { return r.Log().norm() * 180.0 / kPi; }

// A synthetic world: random points, each with its own random descriptor; a keyframe at a
// camera position sees the points in front, each descriptor with a few bits flipped.
struct SyntheticWorld {
  std::vector<Vec3> points;
  std::vector<frontend::Descriptor> descriptors;
  std::mt19937 rng{7};

  SyntheticWorld() {
    std::uniform_real_distribution<double> x(-4.0, 24.0), y(-2.0, 2.0), z(5.0, 12.0);
    for (int i = 0; i < 3000; ++i) {
      points.emplace_back(x(rng), y(rng), z(rng));
      frontend::Descriptor d;
      for (auto& b : d.bits) b = (static_cast<std::uint64_t>(rng()) << 32) | rng();
      descriptors.push_back(d);
    }
  }
  // The keyframe `id` with its camera (identity rotation) at `c` [m].
  void Make(std::uint64_t id, const Vec3& c, LoopKeyframe* kf) {
    const StereoPinhole cam = SimCamera();
    kf->id = id;
    kf->timestamp_ns = static_cast<std::int64_t>(id) * 500000000;
    kf->T_wc = SE3(SO3(), c);
    kf->num_points = 0;
    for (std::size_t i = 0; i < points.size() && kf->num_points < static_cast<int>(loop::kMaxLoopPoints); ++i) {
      const Vec3 p = points[i] - c;
      Vec3 uvu;
      if (!cam.Project(p, &uvu).ok() || !cam.InImage(uvu.x(), uvu.y(), 20.0) || !cam.InImage(uvu.z(), uvu.y())) continue;
      const int k = kf->num_points++;
      kf->points[k] = loop::Point3f{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
      kf->descriptors[k] = descriptors[i];
      for (int f = 0; f < 12; ++f) {
        const unsigned bit = rng() % 256u;
        kf->descriptors[k].bits[bit / 64] ^= std::uint64_t{1} << (bit % 64);
      }
    }
  }
};

// Renders the corridor pair at scenario time t and turns it into a keyframe: the
// front-end, reset, detects and stereo-matches corners in this pair alone.
struct CorridorKeyframes {
  std::unique_ptr<drivers::SimWorld> world = std::make_unique<drivers::SimWorld>();
  std::unique_ptr<frontend::StereoFrontend> fe = std::make_unique<frontend::StereoFrontend>();
  std::vector<std::uint8_t> left, right;
  std::unique_ptr<FrameObservations> obs = std::make_unique<FrameObservations>();

  explicit CorridorKeyframes(drivers::SimScenario scenario) : left(752 * 480), right(752 * 480) {
    REQUIRE_OK(world->Build(scenario, 1, drivers::StereoRigCalibration{}));
    // One fresh pair holds fewer stereo features than a keyframe of the running pipeline,
    // whose tracks add to the new detections (measured in docs/loop_closure.md): a finer
    // detection grid makes up the difference.
    frontend::FrontendConfig fc;
    fc.grid_cell_px = 20;
    REQUIRE_OK(fe->Init(SimCalibration(), fc));
  }
  SE3 Make(std::uint64_t id, double t_s, LoopKeyframe* kf) {
    const drivers::RigPose pose = world->PoseAt(t_s);
    world->Render(pose, 0, id, MutableImageView{left.data(), 752, 480, 752});
    world->Render(world->RightPose(pose), 0, id + 7919, MutableImageView{right.data(), 752, 480, 752});
    fe->Reset();
    (void)fe->ProcessFrame(ImageView{left.data(), 752, 480, 752}, ImageView{right.data(), 752, 480, 752},
                           static_cast<std::int64_t>(t_s * 1e9), obs.get());
    const SE3 gt = FromRig(pose);
    REQUIRE_OK(loop::BuildLoopKeyframe(*obs, fe->left_pyramid().Level(1).View(), fe->model(), id, gt, kf));
    return gt;
  }
};

}  // namespace

TEST_CASE("loop: GIVEN the corridor driven twice WHEN keyframes are queried THEN no false loop, most revisits found") {
  // Two stretches of the corridor one lap apart: the first T seconds of lap 1, then of lap 2
  // (the same places, the orientation's wobble not periodic with the lap). Keyframes every dt.
  CorridorKeyframes ck(drivers::SimScenario::kCorridorLoop);
  const double lap_s = ck.world->DurationS() / 3.0;
  const double span_s = static_cast<double>(test::Frames(20, 8, 3));
  const double dt_s = 0.5;
  LoopDetector det;
  REQUIRE_OK(det.Init(LoopConfig{}, ck.fe->model()));
  auto kf = std::make_unique<LoopKeyframe>();
  std::vector<SE3> gt;
  std::vector<double> times;
  int accepted = 0, false_loops = 0, revisits = 0, found_revisits = 0;
  std::uint64_t id = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (double t = pass * lap_s; t < pass * lap_s + span_s; t += dt_s, ++id) {
      const SE3 pose = ck.Make(id, t, kf.get());
      CHECK(kf->num_points > 60);
      LoopConstraint lc;
      bool found = false;
      REQUIRE_OK(det.Detect(*kf, &lc, &found));
      // A revisit: an eligible keyframe (10 s back, not among the newest 10) within 1 m and 15 deg.
      bool revisit = false;
      for (std::size_t k = 0; k + 10 < gt.size(); ++k) {
        const SE3 rel = gt[k].Inverse() * pose;
        revisit = revisit || (t - times[k] >= 10.0 && rel.translation().norm() <= 1.0 &&
                              AngleDeg(rel.rotation()) <= 15.0);
      }
      if (found) {
        ++accepted;
        const SE3 gt_rel = gt[lc.match_id].Inverse() * pose;
        const SE3 err = gt_rel.Inverse() * lc.T_match_query;
        const bool ok = err.translation().norm() <= 0.5 && AngleDeg(err.rotation()) <= 10.0;
        INFO("loop " << lc.query_id << " -> " << lc.match_id << " error " << err.translation().norm() << " m");
        CHECK(ok);
        false_loops += ok ? 0 : 1;
        found_revisits += ok && revisit ? 1 : 0;
      }
      revisits += revisit ? 1 : 0;
      REQUIRE_OK(det.Insert(*kf));
      gt.push_back(pose);
      times.push_back(t);
    }
  }
  const double recall = revisits > 0 ? static_cast<double>(found_revisits) / revisits : 0.0;
  std::printf("loop, corridor twice: %d keyframes, %d revisits, %d accepted, %d false, recall %.3f\n",
              static_cast<int>(id), revisits, accepted, false_loops, recall);
  CHECK(false_loops == 0);
  if (test::kEmulated) return;  // too short for revisits past the excluded newest keyframes
  REQUIRE(revisits >= (test::kSanitizedBuild ? 8 : 30));
  // Measured on the host: 39 of 40 revisits (0.975); the shorter sanitizer run is not judged.
  if (!test::kSanitizedBuild) CHECK(recall >= 0.85);
}

TEST_CASE("loop: GIVEN the corridor in the database WHEN another world is queried THEN nothing is accepted") {
  // The same texture generator dresses the room: similar patches, other geometry.
  CorridorKeyframes corridor(drivers::SimScenario::kCorridorLoop);
  CorridorKeyframes room(drivers::SimScenario::kAggressiveRotation);
  LoopConfig config;
  config.exclude_recent = 0;
  config.min_separation_s = 0.0;
  LoopDetector det;
  REQUIRE_OK(det.Init(config, corridor.fe->model()));
  auto kf = std::make_unique<LoopKeyframe>();
  const int n = test::kSlowBuild ? 8 : 20;
  for (int k = 0; k < n; ++k) {
    (void)corridor.Make(static_cast<std::uint64_t>(k), 2.5 * k, kf.get());
    REQUIRE_OK(det.Insert(*kf));
  }
  for (int k = 0; k < n / 2; ++k) {
    (void)room.Make(static_cast<std::uint64_t>(1000 + k), 1.4 * k, kf.get());
    LoopConstraint lc;
    bool found = true;
    REQUIRE_OK(det.Detect(*kf, &lc, &found));
    CHECK_FALSE(found);
  }
  CHECK(det.counters().candidates > 0);  // retrieval proposed some: verification refused them
  CHECK(det.counters().accepted == 0);
}

TEST_CASE("loop: eviction thins by insertion number, keeps the newest, counts every eviction") {
  LoopConfig config;
  config.capacity = 16;
  config.protect_recent = 4;
  LoopDetector det;
  REQUIRE_OK(det.Init(config, SimCamera()));
  SyntheticWorld w;
  auto kf = std::make_unique<LoopKeyframe>();
  // Reference: the policy written plainly over insertion numbers n = id + 1.
  std::vector<std::uint64_t> model;
  for (std::uint64_t id = 0; id < 100; ++id) {
    w.Make(id, Vec3(0.1 * static_cast<double>(id), 0.0, 0.0), kf.get());
    REQUIRE_OK(det.Insert(*kf));
    const std::uint64_t n = id + 1;
    if (model.size() == 16) {
      auto victim = model.end();
      int level = 99;
      for (auto it = model.begin(); it != model.end(); ++it) {
        if (*it + 4 > n - 1) continue;  // one of the newest 4 stored
        const int l = __builtin_ctzll(*it);
        if (l < level) {
          level = l;
          victim = it;
        }
      }
      REQUIRE(victim != model.end());
      model.erase(victim);
    }
    model.push_back(n);
  }
  CHECK(det.size() == 16);
  CHECK(det.counters().inserted == 100);
  CHECK(det.counters().evicted == 84);
  std::set<std::uint64_t> stored;
  for (std::uint64_t id = 0; id < 100; ++id) {
    if (det.Find(id) != nullptr) stored.insert(id);
  }
  std::set<std::uint64_t> expected;
  for (std::uint64_t n : model) expected.insert(n - 1);
  CHECK(stored == expected);
  for (std::uint64_t id = 96; id < 100; ++id) CHECK(stored.count(id) == 1);  // the newest 4
  CHECK(stored.count(63) == 1);        // n = 64: the most trailing zeros survives longest
  CHECK(*stored.begin() <= 31);       // the history keeps its early part, thinned
}

TEST_CASE("loop: Insert and Detect use no heap after Init and are deterministic") {
  auto kf = std::make_unique<LoopKeyframe>();
  // Out along x and back: the way back revisits the way out.
  std::vector<Vec3> path;
  for (int k = 0; k <= 80; ++k) path.emplace_back(0.25 * k, 0.0, 0.0);
  for (int k = 80; k >= 0; --k) path.emplace_back(0.25 * k + 0.05, 0.02, 0.0);
  std::vector<LoopConstraint> runs[2];
  for (auto& run : runs) {
    SyntheticWorld w;  // the same seed: the same keyframes in both runs
    LoopConfig config;
    config.capacity = 64;  // evictions happen inside the guarded loop
    config.protect_recent = 16;
    LoopDetector det;
    REQUIRE_OK(det.Init(config, SimCamera()));
    run.reserve(path.size());
    alloc_guard::NoAllocScope scope;
    for (std::size_t k = 0; k < path.size(); ++k) {
      w.Make(k, path[k], kf.get());
      LoopConstraint lc;
      bool found = false;
      if (!det.Detect(*kf, &lc, &found).ok() || !det.Insert(*kf).ok()) break;
      if (found) run.push_back(lc);
    }
    REQUIRE_NO_ALLOCATIONS(scope);
    CHECK(det.counters().inserted == path.size());
    CHECK(det.counters().evicted == path.size() - 64);
  }
  REQUIRE(runs[0].size() > 20);
  REQUIRE(runs[0].size() == runs[1].size());
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const LoopConstraint& a = runs[0][i];
    const LoopConstraint& b = runs[1][i];
    CHECK(a.match_id == b.match_id);
    CHECK(a.inliers == b.inliers);
    CHECK((a.T_match_query.translation() - b.T_match_query.translation()).norm() == 0.0);
    // The truth: the match's camera position minus the query's (identity rotations).
    const Vec3 truth = path[a.query_id] - path[a.match_id];
    CHECK((a.T_match_query.translation() - truth).norm() < 0.01);
  }
}

TEST_CASE("loop: bad input returns a Status and leaves the database as it was") {
  SyntheticWorld w;
  auto kf = std::make_unique<LoopKeyframe>();
  w.Make(1, Vec3(1.0, 0.0, 0.0), kf.get());
  LoopDetector det;
  LoopConstraint lc;
  bool found = true;
  CHECK(det.Insert(*kf).code() == StatusCode::kFailedPrecondition);
  CHECK(det.Detect(*kf, &lc, &found).code() == StatusCode::kFailedPrecondition);
  CHECK_FALSE(found);
  LoopConfig bad;
  bad.min_inliers = 3;
  Status st = det.Init(bad, SimCamera());
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(st.key()) == "loop.min_inliers");
  bad = LoopConfig{};
  bad.capacity = 1 << 20;
  CHECK(std::string(det.Init(bad, SimCamera()).key()) == "loop.capacity");
  CHECK_FALSE(det.Init(LoopConfig{}, StereoPinhole{}).ok());  // a camera without focal length

  REQUIRE_OK(det.Init(LoopConfig{}, SimCamera()));
  REQUIRE_OK(det.Insert(*kf));
  auto nan_pose = std::make_unique<LoopKeyframe>(*kf);
  nan_pose->id = 2;
  nan_pose->T_wc = SE3(SO3(), Vec3(std::nan(""), 0.0, 0.0));
  st = det.Insert(*nan_pose);
  CHECK(st.code() == StatusCode::kInvalidArgument);
  CHECK(std::string(st.key()) == "keyframe.T_wc");
  CHECK(det.Detect(*nan_pose, &lc, &found).code() == StatusCode::kInvalidArgument);
  auto bad_point = std::make_unique<LoopKeyframe>(*kf);
  bad_point->id = 3;
  bad_point->points[5].z = -1.0f;
  st = det.Insert(*bad_point);
  CHECK(std::string(st.key()) == "keyframe.points");
  CHECK(st.index() == 5);
  bad_point->points[5].z = std::nanf("");
  CHECK_FALSE(det.Insert(*bad_point).ok());
  auto too_many = std::make_unique<LoopKeyframe>(*kf);
  too_many->id = 4;
  too_many->num_points = static_cast<int>(loop::kMaxLoopPoints) + 1;
  CHECK(std::string(det.Insert(*too_many).key()) == "keyframe.num_points");
  auto old_id = std::make_unique<LoopKeyframe>(*kf);  // id 1 again
  CHECK(std::string(det.Insert(*old_id).key()) == "keyframe.id");
  CHECK(det.Detect(*kf, nullptr, &found).code() == StatusCode::kInvalidArgument);
  CHECK(det.size() == 1);
  CHECK(det.counters().inserted == 1);
  CHECK(det.counters().rejected_input == 6);
  // BuildLoopKeyframe refuses an empty image and a non-finite pose.
  FrameObservations obs;
  CHECK_FALSE(loop::BuildLoopKeyframe(obs, ImageView{}, SimCamera(), 9, SE3(), kf.get()).ok());
  CHECK(kf->num_points == 0);
  // A keyframe without points is valid: it simply finds nothing.
  kf->id = 10;
  REQUIRE_OK(det.Detect(*kf, &lc, &found));
  CHECK_FALSE(found);
}

TEST_CASE("loop: the newest exclude_recent keyframes are never candidates, also before there are more") {
  SyntheticWorld w;
  LoopConfig config;
  config.exclude_recent = 3;
  config.min_separation_s = 0.0;
  LoopDetector det;
  REQUIRE_OK(det.Init(config, SimCamera()));
  auto kf = std::make_unique<LoopKeyframe>();
  LoopConstraint lc;
  bool found = true;
  for (std::uint64_t id = 0; id < 5; ++id) {
    w.Make(id, Vec3(2.0, 0.0, 0.0), kf.get());  // the same view every time
    REQUIRE_OK(det.Detect(*kf, &lc, &found));
    // Stored before this query: id keyframes, the newest 3 of them excluded.
    CHECK(found == (id > 3));
    if (found) CHECK(lc.match_id + 3 < id);
    REQUIRE_OK(det.Insert(*kf));
  }
}

TEST_CASE("loop: the odometry gate refuses a place the odometry puts far away, unless disabled") {
  // The same view three times, but the odometry puts the query 10 m further on, after 10 m
  // of path: a repeated place. Allowed drift: 0.5 m + 0.05 x 10 m = 1 m.
  for (const double fraction : {0.05, 0.0}) {
    SyntheticWorld w;
    LoopConfig config;
    config.exclude_recent = 0;
    config.min_separation_s = 0.0;
    config.max_drift_fraction = fraction;
    LoopDetector det;
    REQUIRE_OK(det.Init(config, SimCamera()));
    auto kf = std::make_unique<LoopKeyframe>();
    w.Make(0, Vec3(2.0, 0.0, 0.0), kf.get());
    REQUIRE_OK(det.Insert(*kf));
    w.Make(1, Vec3(2.0, 0.0, 0.0), kf.get());
    kf->T_wc = SE3(SO3(), Vec3(2.5, 0.0, 0.0));  // a detour of 0.5 m...
    REQUIRE_OK(det.Insert(*kf));
    w.Make(2, Vec3(2.0, 0.0, 0.0), kf.get());
    kf->T_wc = SE3(SO3(), Vec3(12.0, 0.0, 0.0));  // ... and 9.5 m on: 10 m of path
    LoopConstraint lc;
    bool found = false;
    REQUIRE_OK(det.Detect(*kf, &lc, &found));
    if (fraction > 0.0) {
      CHECK_FALSE(found);
      CHECK(det.counters().drift_rejected == 2);  // both stored views of the place
    } else {
      REQUIRE(found);
      // Matched to keyframe 0 (at 2 m) or 1 (at 2.5 m): the path and the drift since it.
      REQUIRE(lc.match_id <= 1);
      const double since = lc.match_id == 0 ? 10.0 : 9.5;
      CHECK(lc.drift_m == Approx(since).margin(0.05));
      CHECK(lc.path_m == Approx(since).margin(1e-9));
    }
  }
}

TEST_CASE("loop: a verified loop's information is positive definite, scales with 1/sigma^2, and trusts depth least") {
  Mat6 info[2];
  const double sigma[2] = {2.0, 4.0};  // both above the noise-free fit's RMS: sigma is the floor
  for (int k = 0; k < 2; ++k) {
    SyntheticWorld w;
    LoopConfig config;
    config.exclude_recent = 0;
    config.min_separation_s = 0.0;
    config.information_sigma_px = sigma[k];
    LoopDetector det;
    REQUIRE_OK(det.Init(config, SimCamera()));
    auto kf = std::make_unique<LoopKeyframe>();
    w.Make(0, Vec3(0.0, 0.0, 0.0), kf.get());
    REQUIRE_OK(det.Insert(*kf));
    w.Make(1, Vec3(0.3, 0.0, 0.0), kf.get());
    LoopConstraint lc;
    bool found = false;
    REQUIRE_OK(det.Detect(*kf, &lc, &found));
    REQUIRE(found);
    REQUIRE(lc.rms_px < sigma[0]);
    info[k] = lc.information;
  }
  CHECK((info[0] - info[0].transpose()).norm() <= 1e-12 * info[0].norm());
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(info[0]);
  CHECK(eig.eigenvalues().minCoeff() > 0.0);
  CHECK((info[0] - 4.0 * info[1]).norm() <= 1e-9 * info[0].norm());
  // Stereo: the depth (z) of the camera is known least of the three translations.
  CHECK(info[0](2, 2) < info[0](0, 0));
  CHECK(info[0](2, 2) < info[0](1, 1));
}
