// Anchored refinement against a known answer (docs/frontend.md, "Anchored refinement"): a
// rectified rig all but still in front of a textured wall, the view moving by a tenth of a
// pixel per frame out and back over the same noisy images (a palindrome). Tracked frame to frame,
// each step's sub-pixel error becomes the next step's template centre and the errors add up
// along the track; refined against the template of the frame the anchor was taken in, every
// track must come back to where its anchor was taken. Allocation-free and deterministic.
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

constexpr int kW = 320, kH = 240;
constexpr double kF = 300.0;        // [px]
constexpr double kBaseline = 0.5;   // [m]
constexpr double kDisparity = 12.0; // the wall's [px]
constexpr int kOut = 20;            // frames out; the palindrome has 2 kOut + 1

struct Ends {
  int common = 0;              // ids of the second frame still tracked in the last but one
  double median_px = 0.0;      // |last - first| position over them [px]
  double max_px = 0.0;
  FrontendCounters totals;
  std::vector<FrameObservations> frames;
};

// A camera's noise, the same for the same recorded image (seeded by it): 2 grey std dev.
std::vector<std::uint8_t> Noisy(std::vector<std::uint8_t> img, int seed) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(seed) + 77u);
  std::normal_distribution<double> n(0.0, 2.0);
  for (std::uint8_t& p : img) p = static_cast<std::uint8_t>(std::clamp(std::lround(p + n(rng)), 0L, 255L));
  return img;
}

Ends Run(bool anchored) {
  const test::BlobTexture tex(kW + 40, kH + 40, 900, 11);
  FrontendConfig cfg;
  cfg.pyramid_levels = cfg.lk.levels = 3;  // 320x240
  cfg.anchor_refinement = anchored;
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(test::RectifiedCalibration(kW, kH, kF, kBaseline), cfg));
  Ends out;
  std::map<std::uint32_t, StereoObservation> first;
  for (int k = 0; k <= 2 * kOut; ++k) {
    const int j = k <= kOut ? k : 2 * kOut - k;  // the recorded frame played
    const double sx = 10.0 + 0.13 * j, sy = 10.0 + 0.07 * j;
    const std::vector<std::uint8_t> l = Noisy(tex.Render(kW, kH, sx, sy), 2 * j);
    const std::vector<std::uint8_t> r = Noisy(tex.Render(kW, kH, sx + kDisparity, sy), 2 * j + 1);
    FrameObservations obs;
    Status st;
    {
      alloc_guard::NoAllocScope scope;
      st = fe.ProcessFrame(test::View(l, kW, kH), test::View(r, kW, kH),
                           static_cast<std::int64_t>(k) * 50000000LL, &obs);
      REQUIRE_NO_ALLOCATIONS(scope);
    }
    REQUIRE_OK(st);
    // The first pair has no motion prior, so the scale of its step is not known and the
    // anchors are taken in the second frame: compare the second frame with the last but one
    // (the same recorded image).
    if (k == 1) {
      for (const StereoObservation& o : obs.observations) first[o.track_id] = o;
    }
    if (k == 2 * kOut - 1) {
      std::vector<double> e;
      for (const StereoObservation& o : obs.observations) {
        const auto it = first.find(o.track_id);
        if (it == first.end()) continue;
        e.push_back(std::hypot(o.u_left - it->second.u_left, o.v_left - it->second.v_left));
      }
      std::sort(e.begin(), e.end());
      out.common = static_cast<int>(e.size());
      if (!e.empty()) {
        out.median_px = e[e.size() / 2];
        out.max_px = e.back();
      }
    }
    out.frames.push_back(obs);
  }
  out.totals = fe.health().totals;
  return out;
}

}  // namespace

TEST_CASE("anchored refinement: tracks played out and back over the same images return to their anchors") {
  const Ends chained = Run(false);
  const Ends anchored = Run(true);
  INFO("chained: " << chained.common << " tracks, median " << chained.median_px << " px, max "
                   << chained.max_px << "; anchored: " << anchored.common << " tracks, median "
                   << anchored.median_px << " px, max " << anchored.max_px << "; refined "
                   << anchored.totals.anchor_refined << ", renewed " << anchored.totals.anchor_renewed);
  REQUIRE(anchored.common >= 40);
  REQUIRE(chained.common >= 40);
  CHECK(anchored.totals.anchor_refined > 0);
  CHECK(chained.totals.anchor_refined == 0);
  // Back on the second frame's image, refined against the second frame's templates.
  CHECK(anchored.median_px < 0.002);
  CHECK(anchored.max_px < 0.1);
  CHECK(chained.median_px > 10.0 * anchored.median_px);
  // Deterministic: a second run gives the same observations, bit for bit.
  const Ends again = Run(true);
  REQUIRE(again.frames.size() == anchored.frames.size());
  for (std::size_t k = 0; k < again.frames.size(); ++k) {
    REQUIRE(again.frames[k].observations.size() == anchored.frames[k].observations.size());
    for (std::size_t i = 0; i < again.frames[k].observations.size(); ++i) {
      const StereoObservation& a = again.frames[k].observations[i];
      const StereoObservation& b = anchored.frames[k].observations[i];
      REQUIRE(a.track_id == b.track_id);
      REQUIRE(a.u_left == b.u_left);
      REQUIRE(a.v_left == b.v_left);
    }
  }
}
