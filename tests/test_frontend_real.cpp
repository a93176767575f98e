// The front-end on real data: EuRoC V1_01 (raw, rectified by us) and KITTI (pass-through).
// Every test skips with SWBA-SKIP when ../shared/data is absent. No timing assertions.
#include <limits>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "png_reader.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

std::string EurocRoot() { return test::DataDir() + "/euroc_v101_micro"; }
std::string KittiRoot() { return test::DataDir() + "/kitti_seq1"; }

StereoCalibration EurocCalibration() {
  StereoCalibration c;
  const std::string r = EurocRoot() + "/mav0/";
  const Status st = LoadEurocStereoCalibration((r + "cam0/sensor.yaml").c_str(),
                                               (r + "cam1/sensor.yaml").c_str(), &c);
  INFO(st.ToText().c_str);
  REQUIRE(st.ok());
  return c;
}

std::vector<test::StereoPairImages> LoadEuroc(std::size_t max_pairs = 0) {
  std::vector<test::StereoPairImages> pairs;
  int skipped = 0;
  std::string error;
  INFO(error);
  REQUIRE(test::LoadEurocPairs(EurocRoot(), max_pairs, &pairs, &skipped, &error));
  return pairs;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Runs the whole sequence; the per-frame loop runs under the allocation guard.
std::vector<FrameObservations> Run(StereoFrontend* fe, const std::vector<test::StereoPairImages>& pairs) {
  std::vector<FrameObservations> out(pairs.size());
  alloc_guard::NoAllocScope scope;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Status st = fe->ProcessFrame(pairs[k].left.View(), pairs[k].right.View(), pairs[k].timestamp_ns, &out[k]);
    if (!st.ok()) {
      scope.Close();
      FAIL(st.ToText().c_str);
    }
  }
  REQUIRE_NO_ALLOCATIONS(scope);
  return out;
}

std::int64_t TestNowNs() noexcept { return 0; }

void PrintHealth(const char* name, const StereoFrontend& fe) {
  const FrontendCounters& c = fe.health().totals;
  std::printf("%s: frames %llu, detected %llu, tracked %llu, stereo %llu, mono %llu, "
              "lost lk(out %llu, texture %llu, diverged %llu) fb %llu area %llu, "
              "stereo rejects (range %llu, score %llu, ambiguous %llu, lr %llu, flat %llu, right %llu), "
              "ransac runs %llu skipped %llu rejected %llu, reproj %llu, epipolar %llu, unverified %llu, "
              "median track length %.0f (ended+live) %.0f (ended)\n",
              name, static_cast<unsigned long long>(c.frames_ok),
              static_cast<unsigned long long>(c.detected), static_cast<unsigned long long>(c.tracked),
              static_cast<unsigned long long>(c.stereo_matched), static_cast<unsigned long long>(c.mono),
              static_cast<unsigned long long>(c.lk_out_of_image), static_cast<unsigned long long>(c.lk_low_texture),
              static_cast<unsigned long long>(c.lk_diverged), static_cast<unsigned long long>(c.fb_rejected),
              static_cast<unsigned long long>(c.left_valid_area),
              static_cast<unsigned long long>(c.stereo_out_of_range), static_cast<unsigned long long>(c.stereo_low_score),
              static_cast<unsigned long long>(c.stereo_ambiguous), static_cast<unsigned long long>(c.stereo_left_right),
              static_cast<unsigned long long>(c.stereo_flat), static_cast<unsigned long long>(c.stereo_right_invalid),
              static_cast<unsigned long long>(c.ransac_runs), static_cast<unsigned long long>(c.ransac_skipped),
              static_cast<unsigned long long>(c.ransac_rejected), static_cast<unsigned long long>(c.reprojection_rejected),
              static_cast<unsigned long long>(c.epipolar_rejected), static_cast<unsigned long long>(c.unverified),
              fe.MedianTrackLength(true), fe.MedianTrackLength(false));
}

// Ground truth (TUM: t[s] tx ty tz qx qy qz qw, body frame) at the image timestamps.
std::map<std::int64_t, SE3> LoadGroundTruth(const std::vector<test::StereoPairImages>& pairs) {
  std::ifstream f(EurocRoot() + "/groundtruth_openvins/V1_01_easy.txt");
  std::vector<std::pair<double, SE3>> rows;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(s >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    rows.emplace_back(t, SE3(SO3::FromQuaternion(Quat(qw, qx, qy, qz)), Vec3(x, y, z)));
  }
  std::map<std::int64_t, SE3> out;
  for (const auto& p : pairs) {
    const double t = static_cast<double>(p.timestamp_ns) * 1e-9;
    for (const auto& r : rows) {
      if (std::fabs(r.first - t) < 2e-3) {
        out[p.timestamp_ns] = r.second;
        break;
      }
    }
  }
  return out;
}

}  // namespace

TEST_CASE("EuRoC: every pair is processed with zero allocations, tracks survive") {
  SWBA_REQUIRE_DATA(EurocRoot());
  const auto pairs = LoadEuroc();
  REQUIRE(pairs.size() == 95);
  StereoFrontend fe;
  FrontendConfig cfg;
  cfg.now_ns = &TestNowNs;
  REQUIRE_OK(fe.Init(EurocCalibration(), cfg));
  const StereoPinhole& m = fe.model();
  std::printf("EuRoC rectified model: fx %.3f fy %.3f cx %.3f cy %.3f baseline %.5f m, %dx%d\n",
              m.fx, m.fy, m.cx, m.cy, m.baseline, m.width, m.height);
  REQUIRE_OK(m.Validate());
  CHECK(m.baseline == Approx(0.110).margin(0.002));
  const auto obs = Run(&fe, pairs);
  PrintHealth("EuRoC", fe);
  std::size_t total = 0, stereo = 0;
  for (const auto& o : obs) {
    CHECK(o.observations.size() <= kMaxFeatures);
    total += o.observations.size();
    for (const auto& s : o.observations) stereo += s.stereo() ? 1u : 0u;
  }
  std::printf("EuRoC: %.1f observations per frame, %.1f stereo\n", static_cast<double>(total) / static_cast<double>(obs.size()),
              static_cast<double>(stereo) / static_cast<double>(obs.size()));
  CHECK(total / obs.size() > 100);
  CHECK(stereo * 2 > total);
  CHECK(fe.health().totals.tracked > fe.health().totals.detected);
  CHECK(fe.MedianTrackLength(true) >= 5.0);
  // Track ids are unique within a frame.
  for (const auto& o : obs) {
    std::vector<std::uint32_t> ids;
    for (const auto& s : o.observations) ids.push_back(s.track_id);
    std::sort(ids.begin(), ids.end());
    CHECK(std::adjacent_find(ids.begin(), ids.end()) == ids.end());
  }
}

TEST_CASE("EuRoC: rectified stereo matches have a median vertical disparity below 0.5 px") {
  SWBA_REQUIRE_DATA(EurocRoot());
  const auto pairs = LoadEuroc(40);
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(EurocCalibration()));
  // The right image's own pyramid, to run a free 2D LK from each left feature into the
  // right image: its vertical offset measures the rectification (the matcher itself
  // only searches along rows, so it cannot).
  ImagePyramid right, left_copy;
  REQUIRE_OK(right.Init(752, 480, 1));
  REQUIRE_OK(left_copy.Init(752, 480, 1));
  LkParams lk;
  lk.levels = 1;
  std::vector<double> dy, dy_raw;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    FrameObservations o;
    REQUIRE_OK(fe.ProcessFrame(pairs[k].left.View(), pairs[k].right.View(), pairs[k].timestamp_ns, &o));
    if (k % 4 != 0) continue;
    std::memcpy(right.Level(0).data, fe.rectified_right().data, 752 * 480);
    std::memcpy(left_copy.Level(0).data, fe.rectified_left().data, 752 * 480);
    for (const auto& s : o.observations) {
      if (!s.stereo()) continue;
      float u = 0.0f, v = 0.0f;
      if (TrackPoint(left_copy, right, static_cast<float>(s.u_left), static_cast<float>(s.v_left),
                     static_cast<float>(s.u_right), static_cast<float>(s.v_left), lk, &u, &v) != LkOutcome::kOk) {
        continue;
      }
      if (std::fabs(static_cast<double>(u) - s.u_right) > 1.0) continue;  // LK slid along the row to another texture
      dy.push_back(std::fabs(static_cast<double>(v) - s.v_left));
    }
  }
  // The same measurement on the raw (unrectified) pair, for contrast.
  {
    ImagePyramid raw_l, raw_r;
    REQUIRE_OK(raw_l.Init(752, 480, 1));
    REQUIRE_OK(raw_r.Init(752, 480, 1));
    std::memcpy(raw_l.Level(0).data, pairs[0].left.pixels.data(), 752 * 480);
    std::memcpy(raw_r.Level(0).data, pairs[0].right.pixels.data(), 752 * 480);
    StereoFrontend fe0;
    REQUIRE_OK(fe0.Init(EurocCalibration()));
    FrameObservations o;
    REQUIRE_OK(fe0.ProcessFrame(pairs[0].left.View(), pairs[0].right.View(), 0, &o));
    for (const auto& s : o.observations) {
      if (!s.stereo()) continue;
      double ur, vr;
      double ul_raw, vl_raw;
      if (!RectifiedToRaw(fe0.model(), fe0.rectification().R_rect_left, EurocCalibration().left, s.u_left, s.v_left, &ul_raw, &vl_raw)) continue;
      if (!RectifiedToRaw(fe0.model(), fe0.rectification().R_rect_right, EurocCalibration().right, s.u_right, s.v_left, &ur, &vr)) continue;
      dy_raw.push_back(std::fabs(vr - vl_raw));
    }
  }
  REQUIRE(dy.size() > 500);
  const double med = Median(dy);
  std::printf("EuRoC vertical disparity after rectification: median %.3f px over %zu matches "
              "(raw images at the same matches: median %.2f px)\n", med, dy.size(), Median(dy_raw));
  CHECK(med < 0.5);
}

TEST_CASE("EuRoC: stereo depth agrees with the ground-truth motion over 5 frames") {
  SWBA_REQUIRE_DATA(EurocRoot());
  const auto pairs = LoadEuroc();
  const StereoCalibration calib = EurocCalibration();
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(calib));
  const auto obs = Run(&fe, pairs);
  const auto gt = LoadGroundTruth(pairs);
  REQUIRE(gt.size() == pairs.size());
  const StereoPinhole& cam = fe.model();
  const SO3 R_rect = SO3::FromMatrix(fe.rectification().R_rect_left);
  const SE3 T_rect_cam(R_rect, Vec3::Zero());
  std::vector<double> err;
  for (std::size_t k = 0; k + 5 < obs.size(); ++k) {
    const SE3 T_w_ck = gt.at(pairs[k].timestamp_ns) * calib.T_body_left;
    const SE3 T_w_cj = gt.at(pairs[k + 5].timestamp_ns) * calib.T_body_left;
    // Rectified frame k -> rectified frame k+5.
    const SE3 T_j_k = T_rect_cam * T_w_cj.Inverse() * T_w_ck * T_rect_cam.Inverse();
    std::map<std::uint32_t, const StereoObservation*> later;
    for (const auto& s : obs[k + 5].observations) later[s.track_id] = &s;
    for (const auto& s : obs[k].observations) {
      if (!s.stereo()) continue;
      const auto it = later.find(s.track_id);
      if (it == later.end()) continue;
      Vec3 p;
      if (!cam.Triangulate(Vec3(s.u_left, s.v_left, s.u_right), &p).ok()) continue;
      Vec3 uvu;
      if (!cam.Project(T_j_k * p, &uvu).ok()) continue;
      err.push_back(std::hypot(uvu.x() - it->second->u_left, uvu.y() - it->second->v_left));
    }
  }
  REQUIRE(err.size() > 1000);
  const double med = Median(err);
  std::printf("EuRoC depth consistency (triangulate at k, ground truth to k+5, reproject): "
              "median %.3f px over %zu points, 90%% %.2f px\n", med, err.size(),
              [&] { auto v = err; std::sort(v.begin(), v.end()); return v[v.size() * 9 / 10]; }());
  CHECK(med < 2.0);
}

TEST_CASE("EuRoC: same input gives bit-identical output") {
  SWBA_REQUIRE_DATA(EurocRoot());
  const auto pairs = LoadEuroc(20);
  StereoFrontend a, b;
  REQUIRE_OK(a.Init(EurocCalibration()));
  REQUIRE_OK(b.Init(EurocCalibration()));
  const auto oa = Run(&a, pairs);
  const auto ob = Run(&b, pairs);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    REQUIRE(oa[k].observations.size() == ob[k].observations.size());
    for (std::size_t i = 0; i < oa[k].observations.size(); ++i) {
      const auto& x = oa[k].observations[i];
      const auto& y = ob[k].observations[i];
      CHECK(x.track_id == y.track_id);
      CHECK(std::memcmp(&x.u_left, &y.u_left, sizeof(double)) == 0);
      CHECK(std::memcmp(&x.v_left, &y.v_left, sizeof(double)) == 0);
      CHECK(std::memcmp(&x.u_right, &y.u_right, sizeof(double)) == 0);
    }
  }
}

TEST_CASE("EuRoC: uninformative and bad frames in the middle of the sequence are refused and tracking recovers") {
  SWBA_REQUIRE_DATA(EurocRoot());
  const auto pairs = LoadEuroc(12);
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(EurocCalibration()));
  std::vector<std::uint8_t> black(752 * 480, 0), saturated(752 * 480, 255);
  const ImageView bv{black.data(), 752, 480, 752}, sv{saturated.data(), 752, 480, 752};
  const ImageView wrong{pairs[0].left.pixels.data(), 640, 480, 752};
  FrameObservations o;
  alloc_guard::NoAllocScope scope;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    // A black pair and a saturated right image: skipped, the tracks survive (the frame
    // after is tracked against the last good one). A wrong size: every track dropped.
    if (k == 4) CHECK(fe.ProcessFrame(bv, bv, pairs[k].timestamp_ns - 1, &o).code() == StatusCode::kDataLoss);
    if (k == 5) CHECK(fe.ProcessFrame(pairs[k].left.View(), sv, pairs[k].timestamp_ns - 1, &o).code() == StatusCode::kDataLoss);
    if (k == 6) CHECK(fe.ProcessFrame(wrong, wrong, 3, &o).code() == StatusCode::kInvalidArgument);
    REQUIRE_OK(fe.ProcessFrame(pairs[k].left.View(), pairs[k].right.View(), pairs[k].timestamp_ns, &o));
    CHECK(o.observations.size() > 100);
    if (k == 4 || k == 5) CHECK(fe.health().last.tracked > 100);  // tracked through
    if (k == 6) CHECK(fe.health().last.tracked == 0);              // re-detected
    if (k == 8) CHECK(fe.health().last.tracked > 100);
  }
  REQUIRE_NO_ALLOCATIONS(scope);
  CHECK(fe.health().totals.bad_contrast == 2);
  CHECK(fe.health().totals.uninformative == 2);
  CHECK(fe.health().totals.bad_size == 1);
}

TEST_CASE("KITTI: rectified pairs pass through, track and match with zero allocations") {
  SWBA_REQUIRE_DATA(KittiRoot());
  std::vector<test::StereoPairImages> pairs;
  std::string error;
  REQUIRE(test::LoadKittiPairs(KittiRoot(), 0, &pairs, &error));
  REQUIRE(pairs.size() == 51);
  StereoCalibration calib;
  REQUIRE_OK(LoadKittiCalibration((KittiRoot() + "/calib.txt").c_str(), pairs[0].left.width, pairs[0].left.height, &calib));
  StereoFrontend fe;
  FrontendConfig cfg;
  // KITTI moves 1.2 m per frame: a 4-level pyramid for the larger image motion, and the
  // wider disparity range of the 0.54 m baseline.
  cfg.pyramid_levels = 4;
  cfg.lk.levels = 4;
  cfg.stereo.max_disparity_px = 160;
  REQUIRE_OK(fe.Init(calib, cfg));
  CHECK(fe.rectification().pass_through);
  CHECK(fe.model().fx == 707.0912);
  CHECK(fe.model().cx == 601.8873);
  CHECK(fe.model().baseline == Approx(0.5372).margin(1e-4));
  const auto obs = Run(&fe, pairs);
  PrintHealth("KITTI", fe);
  CHECK(std::memcmp(fe.rectified_left().data, pairs.back().left.pixels.data(), pairs.back().left.pixels.size()) == 0);
  std::size_t total = 0, stereo = 0;
  for (const auto& o : obs) {
    total += o.observations.size();
    for (const auto& s : o.observations) stereo += s.stereo() ? 1u : 0u;
  }
  std::printf("KITTI: %.1f observations per frame, %.1f stereo, median track length %.0f\n",
              static_cast<double>(total) / static_cast<double>(obs.size()),
              static_cast<double>(stereo) / static_cast<double>(obs.size()), fe.MedianTrackLength(true));
  CHECK(total / obs.size() > 100);
  CHECK(stereo * 3 > total);
  // Half the features die per frame at this speed (scale change under a translation-only
  // LK): the track length is reported, the tracking itself checked by count.
  CHECK(fe.health().totals.tracked > 100u * 50u);
}
