// The front-end under large motion, on synthetic stereo images with a known answer: a
// textured wall facing a rectified rig that drives towards it (or away), so that every
// feature's depth, scale change and disparity are known (docs/frontend.md, "Temporal
// tracking"). LK with a predicted scale; the predicted scale and disparity through the whole
// front-end; the re-prediction when the prior is missing (start-up at speed) or wrong (a
// reversal); mono features predicted at their stereo neighbours' depth.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <set>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "estimator/frontend/lk_tracker.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

constexpr int kW = 320, kH = 240;
constexpr double kF = 300.0;       // [px]
constexpr double kBaseline = 0.5;  // [m]
constexpr double kCx = 0.5 * (kW - 1), kCy = 0.5 * (kH - 1);

// Gaussian blobs on the plane z = 0 of the world, in metres; the camera looks along +z from
// z = -depth. Rendered per blob over its image box (the mapping plane -> image is a scale and
// a shift, so each blob stays a Gaussian of sigma f s / depth pixels).
class Wall {
 public:
  explicit Wall(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> ux(-8.0, 8.0), uy(-6.0, 6.0), us(0.035, 0.09),
        ua(-90.0, 90.0);
    for (int i = 0; i < 2400; ++i) blobs_.push_back({ux(rng), uy(rng), us(rng), ua(rng)});
  }
  // The image of a camera at x = cam_x, depth `depth` in front of the wall; `blank_u0..u1`:
  // columns left flat grey (0 = none).
  std::vector<std::uint8_t> Render(double depth, double cam_x, int blank_u0 = 0,
                                   int blank_u1 = 0) const {
    std::vector<double> acc(static_cast<std::size_t>(kW * kH), 128.0);
    const double px_per_m = kF / depth;
    for (const test::Blob& b : blobs_) {
      const double bu = kCx + (b.x - cam_x) * px_per_m, bv = kCy + b.y * px_per_m;
      const double s = b.sigma * px_per_m, r = 4.0 * s;
      const int x0 = std::max(0, static_cast<int>(std::floor(bu - r))),
                x1 = std::min(kW - 1, static_cast<int>(std::ceil(bu + r)));
      const int y0 = std::max(0, static_cast<int>(std::floor(bv - r))),
                y1 = std::min(kH - 1, static_cast<int>(std::ceil(bv + r)));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const double dx = x - bu, dy = y - bv;
          acc[static_cast<std::size_t>(y * kW + x)] +=
              b.amplitude * std::exp(-(dx * dx + dy * dy) / (2.0 * s * s));
        }
      }
    }
    std::vector<std::uint8_t> img(acc.size());
    for (std::size_t i = 0; i < acc.size(); ++i) {
      const int u = static_cast<int>(i % kW);
      const double v = (u >= blank_u0 && u < blank_u1) ? 128.0 : std::clamp(acc[i], 0.0, 255.0);
      img[i] = static_cast<std::uint8_t>(std::lround(v));
    }
    return img;
  }

 private:
  std::vector<test::Blob> blobs_;
};

// A stereo sequence: the rig at the given depths in front of the wall, 100 ms apart.
struct Drive {
  std::vector<double> depth;  // [m]
  std::vector<std::vector<std::uint8_t>> left, right;
  std::vector<std::int64_t> t_ns;
  Drive(const Wall& wall, const std::vector<double>& depths, int blank_right_u0 = 0,
        int blank_right_u1 = 0)
      : depth(depths) {
    for (double d : depths) {
      left.push_back(wall.Render(d, 0.0));
      right.push_back(wall.Render(d, kBaseline, blank_right_u0, blank_right_u1));
      t_ns.push_back(static_cast<std::int64_t>(t_ns.size()) * 100000000LL);
    }
  }
};

// Per frame, against the truth: a point of the wall at (u, v) in frame k-1 is at
// c + (u - c) depth[k-1] / depth[k] in frame k, with the disparity f b / depth[k].
struct FrameCount {
  std::size_t previous = 0;  // the previous frame's observations
  std::size_t visible = 0;   // ... whose true position is at least 8 px inside this frame
  std::size_t kept = 0;      // ... visible ones whose track continues in this frame
  std::size_t kept_stereo = 0;
  double median_error_px = 0.0;            // of the kept tracks' positions
  double median_disparity_error_px = 0.0;  // of the kept stereo ones' disparities
  double KeptOfVisible() const {
    return static_cast<double>(kept) / static_cast<double>(std::max<std::size_t>(visible, 1));
  }
};

double Median(std::vector<double> v) {
  if (v.empty()) return 1e9;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Runs the drive and compares each frame's tracks with the truth.
std::vector<FrameCount> Run(const Drive& d, const FrontendConfig& cfg, FrontendHealth* health,
                            std::vector<FrameObservations>* all = nullptr) {
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(test::RectifiedCalibration(kW, kH, kF, kBaseline), cfg));
  std::vector<FrameCount> counts;
  FrameObservations prev, obs;
  for (std::size_t k = 0; k < d.left.size(); ++k) {
    REQUIRE_OK(fe.ProcessFrame(test::View(d.left[k], kW, kH), test::View(d.right[k], kW, kH),
                               d.t_ns[k], &obs));
    FrameCount c;
    c.previous = prev.observations.size();
    std::vector<double> err, disparity_err;
    for (const StereoObservation& p : prev.observations) {
      const double s = d.depth[k - (k > 0 ? 1 : 0)] / d.depth[k];
      const double tu = kCx + (p.u_left - kCx) * s, tv = kCy + (p.v_left - kCy) * s;
      if (tu < 8.0 || tv < 8.0 || tu > kW - 9.0 || tv > kH - 9.0) continue;
      ++c.visible;
      for (const StereoObservation& o : obs.observations) {
        if (o.track_id != p.track_id) continue;
        ++c.kept;
        err.push_back(std::hypot(o.u_left - tu, o.v_left - tv));
        if (o.stereo()) {
          ++c.kept_stereo;
          disparity_err.push_back(std::fabs(o.u_left - o.u_right - kF * kBaseline / d.depth[k]));
        }
      }
    }
    c.median_error_px = Median(err);
    c.median_disparity_error_px = Median(disparity_err);
    counts.push_back(c);
    if (all != nullptr) all->push_back(obs);
    prev = obs;
  }
  *health = fe.health();
  return counts;
}

FrontendConfig Config() {
  FrontendConfig cfg;
  cfg.pyramid_levels = cfg.lk.levels = 3;  // 320x240: the top level is 80x60
  return cfg;
}

ImagePyramid Pyramid(const std::vector<std::uint8_t>& img) {
  ImagePyramid p;
  REQUIRE_OK(p.Init(kW, kH, 3));
  std::memcpy(p.Level(0).data, img.data(), img.size());
  p.Build();
  return p;
}

}  // namespace

TEST_CASE("LK with the predicted scale follows a patch that grew by a third") {
  // From 8 m to 6 m in front of the wall: every patch grows by 8 / 6, a point at (u, v) moves
  // to c + (u - c) 4 / 3. Both trackers start at the true position, so only the scale differs.
  const Wall wall(5);
  const ImagePyramid a = Pyramid(wall.Render(8.0, 0.0)), b = Pyramid(wall.Render(6.0, 0.0));
  const float s = 8.0f / 6.0f;
  LkParams lk;
  lk.levels = 3;
  int tried = 0, ok_scaled = 0, ok_plain = 0, back_ok = 0;
  std::vector<double> err_scaled, err_plain;
  for (int y = 40; y <= kH - 40; y += 8) {
    for (int x = 40; x <= kW - 40; x += 8) {
      const float u = static_cast<float>(x), v = static_cast<float>(y);
      const float tu = static_cast<float>(kCx) + (u - static_cast<float>(kCx)) * s;
      const float tv = static_cast<float>(kCy) + (v - static_cast<float>(kCy)) * s;
      if (tu < 12.0f || tv < 12.0f || tu > kW - 13.0f || tv > kH - 13.0f)
        continue;  // leaves the view
      ++tried;
      float ou = 0.0f, ov = 0.0f;
      if (TrackPointScaled(a, b, u, v, tu, tv, s, lk, &ou, &ov) == LkOutcome::kOk) {
        ++ok_scaled;
        err_scaled.push_back(std::hypot(ou - tu, ov - tv));
        float bu = 0.0f, bv = 0.0f;  // and back with the inverse scale
        if (TrackPointScaled(b, a, ou, ov, u, v, 1.0f / s, lk, &bu, &bv) == LkOutcome::kOk &&
            std::hypot(bu - u, bv - v) < 0.5f) {
          ++back_ok;
        }
      }
      if (TrackPoint(a, b, u, v, tu, tv, lk, &ou, &ov) == LkOutcome::kOk) {
        ++ok_plain;
        err_plain.push_back(std::hypot(ou - tu, ov - tv));
      }
    }
  }
  REQUIRE(err_scaled.size() > 100);
  std::sort(err_scaled.begin(), err_scaled.end());
  std::sort(err_plain.begin(), err_plain.end());
  const double med_scaled = err_scaled[err_scaled.size() / 2];
  const double med_plain = err_plain.empty() ? 1e9 : err_plain[err_plain.size() / 2];
  INFO("of " << tried << ": scaled " << ok_scaled << " (median error " << med_scaled << " px, back "
             << back_ok << "), plain " << ok_plain << " (median " << med_plain << " px)");
  CHECK(ok_scaled > 0.9 * tried);
  CHECK(med_scaled < 0.1);
  CHECK(back_ok > 0.9 * ok_scaled);
  // The unscaled template fits the grown patch worse: it ends farther from the truth.
  CHECK(med_plain > 2.0 * med_scaled);
  // A scale of 1 is TrackPoint itself, bit for bit.
  float u1 = 0.0f, v1 = 0.0f, u2 = 0.0f, v2 = 0.0f;
  REQUIRE(TrackPoint(a, a, 100.3f, 90.7f, 101.0f, 91.0f, lk, &u1, &v1) == LkOutcome::kOk);
  REQUIRE(TrackPointScaled(a, a, 100.3f, 90.7f, 101.0f, 91.0f, 1.0f, lk, &u2, &v2) ==
          LkOutcome::kOk);
  CHECK(std::memcmp(&u1, &u2, sizeof(float)) == 0);
  CHECK(std::memcmp(&v1, &v2, sizeof(float)) == 0);
}

TEST_CASE(
    "GIVEN a rig driving at a wall at 2 m per frame WHEN tracked THEN the predicted scale and "
    "disparity keep the tracks accurate and stereo") {
  // 12 -> 4 m: patches grow 1.2, 1.25, 1.33, 1.5x per frame, disparities 12.5, 15, 18.8, 25,
  // 37.5 px (the last step moves them 12.5 px, beyond the +-6 px around the previous one).
  const Wall wall(7);
  const Drive d(wall, {12.0, 10.0, 8.0, 6.0, 4.0});
  FrontendConfig on = Config();
  FrontendConfig no_scale = on;
  no_scale.predicted_scale = false;
  FrontendConfig no_disparity = on;
  no_disparity.predicted_disparity = false;
  FrontendHealth h_on, h_scale, h_disp;
  const auto c_on = Run(d, on, &h_on);
  const auto c_scale = Run(d, no_scale, &h_scale);
  const auto c_disp = Run(d, no_disparity, &h_disp);
  for (std::size_t k = 2; k < c_on.size(); ++k) {
    INFO("frame " << k << ": kept " << c_on[k].kept << " of " << c_on[k].visible << " visible ("
                  << c_on[k].kept_stereo << " stereo), position error " << c_on[k].median_error_px
                  << " px, disparity error " << c_on[k].median_disparity_error_px
                  << " px; without the scale: kept " << c_scale[k].kept << ", error "
                  << c_scale[k].median_error_px << " px; without the predicted disparity: "
                  << c_disp[k].kept_stereo << " stereo");
    CHECK(c_on[k].KeptOfVisible() > 0.75);
    CHECK(static_cast<double>(c_on[k].kept_stereo) > 0.8 * static_cast<double>(c_on[k].kept));
    CHECK(c_on[k].median_error_px < 0.15);
    CHECK(c_on[k].median_disparity_error_px < 0.2);
    // The unscaled template settles off the grown patch's centre.
    CHECK(c_scale[k].median_error_px > 2.0 * c_on[k].median_error_px);
  }
  // The last step: the search around the previous disparity alone finds few matches.
  CHECK(static_cast<double>(c_disp[4].kept_stereo) <
        0.3 * static_cast<double>(c_on[4].kept_stereo));
  CHECK(h_on.totals.scale_predicted > 100u);
  CHECK(h_on.totals.disparity_predicted > 100u);
  CHECK(h_scale.totals.scale_predicted == 0u);
}

TEST_CASE(
    "GIVEN a rig already moving at the first frame WHEN it starts THEN the re-prediction tracks "
    "the first pair") {
  // No motion prior exists at the first pair: LK starts from zero motion, which the far
  // centre of the image survives and the periphery (moving 20-30 px) does not. The tracks
  // that came through measure the motion, which re-predicts the rest.
  const Wall wall(11);
  const Drive d(wall, {10.0, 7.5});
  FrontendConfig on = Config();
  FrontendConfig off = on;
  off.reprediction = false;
  FrontendHealth h_on, h_off;
  const auto c_on = Run(d, on, &h_on);
  const auto c_off = Run(d, off, &h_off);
  INFO("first pair: kept " << c_on[1].kept << " of " << c_on[1].visible
                           << " visible with the re-prediction ("
                           << h_on.totals.reprediction_recovered << " recovered), " << c_off[1].kept
                           << " without");
  CHECK(h_on.totals.reprediction_runs == 1u);
  CHECK(h_on.totals.reprediction_no_motion == 0u);
  CHECK(h_on.totals.reprediction_recovered > 15u);
  CHECK(c_on[1].KeptOfVisible() > 0.7);
  CHECK(c_off[1].KeptOfVisible() < 0.4);
  CHECK(c_on[1].median_error_px < 0.15);
  CHECK(h_off.totals.reprediction_runs == 0u);
}

TEST_CASE(
    "GIVEN steady approach WHEN the motion reverses THEN the re-prediction recovers the tracks the "
    "prior lost") {
  // 12, 10, 8 m, then back to 10 m: the prior expects 6 m (patches 1.33x larger), the frame
  // shows them 0.8x smaller. The re-prediction measures the reversal from the tracks that came
  // through (the centre) and re-predicts the rest at their depths and scales.
  const Wall wall(13);
  const Drive d(wall, {12.0, 10.0, 8.0, 10.0});
  FrontendConfig on = Config();
  on.relocalisation = false;  // the re-prediction alone
  FrontendConfig off = on;
  off.reprediction = false;
  FrontendHealth h_on, h_off;
  const auto c_on = Run(d, on, &h_on);
  const auto c_off = Run(d, off, &h_off);
  INFO("after the reversal: kept "
       << c_on[3].kept << " of " << c_on[3].visible << " visible with the re-prediction ("
       << h_on.totals.reprediction_recovered << " recovered), " << c_off[3].kept << " without");
  CHECK(c_on[3].KeptOfVisible() > 0.55);
  CHECK(c_off[3].KeptOfVisible() < 0.25);
  CHECK(c_on[3].median_error_px < 0.15);
  CHECK(h_on.totals.reprediction_recovered > 30u);
}

TEST_CASE(
    "GIVEN mono features beside stereo ones WHEN the rig drives on THEN they are predicted at "
    "their neighbours' depth") {
  // Columns 200-259 of the right image are flat: the left features whose match falls there
  // stay mono. Their neighbours' depth predicts them as well as their own would.
  const Wall wall(17);
  const Drive d(wall, {12.0, 10.0, 8.0, 6.0}, 200, 260);
  FrontendConfig on = Config();
  on.reprediction = false;  // pass 1 alone: the guess must be right the first time
  FrontendConfig off = on;
  off.mono_depth_radius_px = 0;
  FrontendHealth h_on, h_off;
  std::vector<FrameObservations> o_on, o_off;
  (void)Run(d, on, &h_on, &o_on);
  (void)Run(d, off, &h_off, &o_off);
  // Per run: of the mono features in frames 1..n-2, how many continue in the next frame.
  auto mono_kept = [](const std::vector<FrameObservations>& o) {
    std::size_t mono = 0, kept = 0;
    for (std::size_t k = 1; k + 1 < o.size(); ++k) {
      std::set<std::uint32_t> next;
      for (const StereoObservation& s : o[k + 1].observations) next.insert(s.track_id);
      for (const StereoObservation& s : o[k].observations) {
        if (s.stereo()) continue;
        ++mono;
        kept += next.count(s.track_id);
      }
    }
    return std::make_pair(mono, kept);
  };
  const auto m_on = mono_kept(o_on), m_off = mono_kept(o_off);
  INFO("mono features kept: " << m_on.second << " of " << m_on.first
                              << " at the neighbours' depth, " << m_off.second << " of "
                              << m_off.first << " by their image motion");
  REQUIRE(m_on.first > 20u);
  REQUIRE(m_off.first > 20u);
  CHECK(h_on.totals.mono_depth_guess > 20u);
  CHECK(h_off.totals.mono_depth_guess == 0u);
  CHECK(static_cast<double>(m_on.second) / static_cast<double>(m_on.first) >
        static_cast<double>(m_off.second) / static_cast<double>(m_off.first) + 0.2);
}

TEST_CASE(
    "GIVEN steady approach WHEN the rig jumps sideways THEN relocalisation measures the jump and "
    "the tracks continue") {
  // 10, 9, 8 m, then 7.5 m and 2 m to the side in one frame: every point moves 80 px against
  // the prior, all at the same depth, so no track comes through to measure the motion (the
  // re-prediction has none) and the shift is beyond the rescue's search (12 px at the top
  // level). The descriptors match without any guess; their RANSAC motion re-predicts the
  // tracks.
  const Wall wall(23);
  const std::vector<double> depth = {10.0, 9.0, 8.0, 7.5}, cam_x = {0.0, 0.0, 0.0, 2.0};
  std::vector<std::vector<std::uint8_t>> left, right;
  for (std::size_t k = 0; k < depth.size(); ++k) {
    left.push_back(wall.Render(depth[k], cam_x[k]));
    right.push_back(wall.Render(depth[k], cam_x[k] + kBaseline));
  }
  auto run = [&](const FrontendConfig& cfg, FrontendHealth* h, double* kept_of_visible,
                 double* median_error_px) {
    StereoFrontend fe;
    REQUIRE_OK(fe.Init(test::RectifiedCalibration(kW, kH, kF, kBaseline), cfg));
    FrameObservations prev, obs;
    for (std::size_t k = 0; k < depth.size(); ++k) {
      REQUIRE_OK(fe.ProcessFrame(test::View(left[k], kW, kH), test::View(right[k], kW, kH),
                                 static_cast<std::int64_t>(k) * 100000000LL, &obs));
      if (k + 1 == depth.size()) {
        std::size_t visible = 0, kept = 0;
        std::vector<double> err;
        for (const StereoObservation& p : prev.observations) {
          const double s = depth[k - 1] / depth[k];
          const double tu = kCx + (p.u_left - kCx) * s + (cam_x[k - 1] - cam_x[k]) * kF / depth[k];
          const double tv = kCy + (p.v_left - kCy) * s;
          if (tu < 8.0 || tv < 8.0 || tu > kW - 9.0 || tv > kH - 9.0) continue;
          ++visible;
          for (const StereoObservation& o : obs.observations) {
            if (o.track_id != p.track_id) continue;
            ++kept;
            err.push_back(std::hypot(o.u_left - tu, o.v_left - tv));
          }
        }
        *kept_of_visible = static_cast<double>(kept) / static_cast<double>(std::max<std::size_t>(visible, 1));
        *median_error_px = Median(err);
      }
      prev = obs;
    }
    *h = fe.health();
  };
  FrontendConfig on = Config();
  FrontendConfig off = on;
  off.relocalisation = false;
  FrontendHealth h_on, h_off;
  double kept_on = 0.0, kept_off = 0.0, err_on = 0.0, err_off = 0.0;
  run(on, &h_on, &kept_on, &err_on);
  run(off, &h_off, &kept_off, &err_off);
  INFO("after the jump: " << kept_on << " of the visible tracks kept with relocalisation ("
                          << h_on.totals.relocalisation_matches << " descriptor matches, "
                          << h_on.totals.relocalisation_recovered << " recovered, median error "
                          << err_on << " px), " << kept_off << " without");
  CHECK(h_on.totals.reprediction_no_motion >= 1u);
  CHECK(h_on.totals.relocalisation_runs == 1u);
  CHECK(h_on.totals.relocalisation_no_motion == 0u);
  CHECK(h_on.totals.relocalisation_recovered > 30u);
  CHECK(kept_on > 0.6);
  CHECK(err_on < 0.2);
  CHECK(h_off.totals.relocalisation_runs == 0u);
  CHECK(kept_off < 0.35);
  CHECK(kept_on > kept_off + 0.4);
}

TEST_CASE("the motion pieces keep the front-end deterministic and allocation-free") {
  const Wall wall(19);
  const Drive d(wall, {12.0, 10.0, 8.0, 10.0});
  const FrontendConfig cfg = Config();
  StereoFrontend a, b;
  REQUIRE_OK(a.Init(test::RectifiedCalibration(kW, kH, kF, kBaseline), cfg));
  REQUIRE_OK(b.Init(test::RectifiedCalibration(kW, kH, kF, kBaseline), cfg));
  FrameObservations oa, ob;
  for (std::size_t k = 0; k < d.left.size(); ++k) {
    const ImageView l = test::View(d.left[k], kW, kH), r = test::View(d.right[k], kW, kH);
    Status st;
    {
      alloc_guard::NoAllocScope scope;
      st = a.ProcessFrame(l, r, d.t_ns[k], &oa);
      REQUIRE_NO_ALLOCATIONS(scope);
    }
    REQUIRE_OK(st);
    REQUIRE_OK(b.ProcessFrame(l, r, d.t_ns[k], &ob));
    REQUIRE(oa.observations.size() == ob.observations.size());
    for (std::size_t i = 0; i < oa.observations.size(); ++i) {
      CHECK(oa.observations[i].track_id == ob.observations[i].track_id);
      CHECK(std::memcmp(&oa.observations[i].u_left, &ob.observations[i].u_left, sizeof(double)) ==
            0);
      CHECK(std::memcmp(&oa.observations[i].v_left, &ob.observations[i].v_left, sizeof(double)) ==
            0);
    }
  }
  CHECK(a.health().totals.reprediction_runs > 0u);
  CHECK(a.health().totals.scale_predicted > 0u);
}
