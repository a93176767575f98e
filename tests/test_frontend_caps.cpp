// The front-end's per-frame work caps (docs/frontend.md, "Work caps"): for each cap an input
// that reaches it, the documented degradation and its counter, a valid output, no heap.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>
#include <vector>

#include "estimator/frontend/frontend.hpp"
#include "test_frontend_synthetic.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::frontend;

namespace {

// A fronto-parallel texture seen by a rectified pair (8 px of disparity): frame k shows the
// content moved by (-su, -sv) px.
struct Sequence {
  static constexpr int kW = 320, kH = 240;
  test::BlobTexture tex{kW + 120, kH + 60, 1300, 23};
  std::vector<std::vector<std::uint8_t>> left, right;
  void Add(double su, double sv) {
    left.push_back(tex.Render(kW, kH, 10.0 + su, 10.0 + sv));
    right.push_back(tex.Render(kW, kH, 18.0 + su, 10.0 + sv));
  }
  ImageView L(std::size_t k) const { return test::View(left[k], kW, kH); }
  ImageView R(std::size_t k) const { return test::View(right[k], kW, kH); }
};

// Steady motion for three frames, then a 30 px jump (the motion prior is wrong for every
// track: the zero-motion retry, re-prediction, relocalisation and the rescue all run).
Sequence SteadyThenJump() {
  Sequence s;
  for (double su : {0.0, 2.0, 4.0, 34.0}) s.Add(su, su > 10.0 ? 3.0 : 0.0);
  return s;
}

FrontendConfig SmallConfig() {
  FrontendConfig cfg;
  cfg.pyramid_levels = cfg.lk.levels = 3;  // 320x240: the top level is 80x60
  return cfg;
}

// One LK attempt at its worst for SmallConfig: forward and backward, 3 levels x (1 + 10).
constexpr int kAttempt = 2 * 3 * 11;

// Every observation finite, inside the image, with a non-negative disparity or none; ids unique.
void CheckValid(const FrameObservations& obs) {
  std::set<std::uint32_t> ids;
  for (const StereoObservation& o : obs.observations) {
    CHECK(std::isfinite(o.u_left));
    CHECK(std::isfinite(o.v_left));
    CHECK(o.u_left >= 0.0);
    CHECK(o.u_left < Sequence::kW);
    CHECK(o.v_left >= 0.0);
    CHECK(o.v_left < Sequence::kH);
    if (!std::isnan(o.u_right)) CHECK(o.u_right <= o.u_left + 1e-9);
    CHECK(ids.insert(o.track_id).second);
  }
}

struct Run {
  std::vector<FrameObservations> out;
  std::vector<FrameStats> last;          // per frame
  std::vector<FrontendCounters> totals;  // per frame, after it
  FrontendHealth health;
};

// Runs the sequence under the allocation guard, checking every output.
Run RunSequence(const Sequence& s, const FrontendConfig& cfg) {
  Run r;
  StereoFrontend fe;
  REQUIRE_OK(fe.Init(test::RectifiedCalibration(Sequence::kW, Sequence::kH, 300.0, 0.1), cfg));
  r.out.resize(s.left.size());
  r.last.reserve(s.left.size());
  r.totals.reserve(s.left.size());
  {
    alloc_guard::NoAllocScope scope;
    for (std::size_t k = 0; k < s.left.size(); ++k) {
      const Status st = fe.ProcessFrame(s.L(k), s.R(k), static_cast<std::int64_t>(k) * 50000000, &r.out[k]);
      CHECK(st.ok());
      r.last.push_back(fe.health().last);
      r.totals.push_back(fe.health().totals);
    }
    REQUIRE_NO_ALLOCATIONS(scope);
  }
  for (const FrameObservations& o : r.out) CheckValid(o);
  r.health = fe.health();
  return r;
}

}  // namespace

TEST_CASE("GIVEN a tight LK cap WHEN the image jumps THEN retries give way before any track is dropped") {
  const Sequence s = SteadyThenJump();
  FrontendConfig base = SmallConfig();
  base.lk.epsilon_px = 0.0f;  // every LK call at full depth: an attempt costs its worst
  const Run free_run = RunSequence(s, base);
  REQUIRE(free_run.health.totals.lk_cap_frames == 0);
  // Enough for every track's first attempt at its worst in every frame, no more.
  std::size_t n_max = 0;
  for (int k = 0; k < 3; ++k) n_max = std::max(n_max, free_run.out[static_cast<std::size_t>(k)].observations.size());
  REQUIRE(n_max > 30);
  FrontendConfig cfg = base;
  cfg.max_lk_iterations = static_cast<int>(n_max) * kAttempt;
  const Run capped = RunSequence(s, cfg);
  INFO("tracks <= " << n_max << ", cap " << cfg.max_lk_iterations << ", jump frame used "
                    << capped.last[3].lk_iterations << " (uncapped " << free_run.last[3].lk_iterations << ")");
  REQUIRE(capped.out[2].observations.size() == free_run.out[2].observations.size());
  // The uncapped jump frame needs more than the cap (the cap binds there) ...
  REQUIRE(free_run.last[3].lk_iterations > cfg.max_lk_iterations);
  for (const FrameStats& f : capped.last) CHECK(f.lk_iterations <= cfg.max_lk_iterations);
  const FrontendCounters& before = capped.totals[2];
  const FrontendCounters& after = capped.totals[3];
  CHECK(after.lk_cap_frames == before.lk_cap_frames + 1);
  CHECK(after.lk_cap_retries > before.lk_cap_retries);  // ... and gave way with retries
  CHECK(after.lk_cap_dropped == before.lk_cap_dropped);  // every track had its first attempt
  CHECK(free_run.health.totals.lk_cap_retries == 0);
  CHECK(free_run.health.totals.lk_iterations_max == static_cast<std::uint64_t>(free_run.last[3].lk_iterations));
  // Fewer recovered than without the cap, but the output is still a valid frame (CheckValid).
  CHECK(capped.last[3].tracked < free_run.last[3].tracked);
}

TEST_CASE("GIVEN an LK cap below one attempt per track THEN the youngest tracks end without one") {
  const Sequence s = SteadyThenJump();
  FrontendConfig cfg = SmallConfig();
  cfg.max_lk_iterations = 3 * kAttempt;  // 3 tracks' first attempts at their worst, ~70 live
  const Run capped = RunSequence(s, cfg);
  const FrontendCounters& c = capped.health.totals;
  CHECK(c.lk_cap_dropped > 0);
  CHECK(c.lk_cap_frames >= 1);
  for (const FrameStats& f : capped.last) CHECK(f.lk_iterations <= cfg.max_lk_iterations);
  // Frame 1 tracks from frame 0, whose tracks are in id order: the ones tracked on are the
  // oldest, i.e. every surviving id is below every id that got no attempt.
  const FrameObservations& f0 = capped.out[0];
  REQUIRE(f0.observations.size() > 40);
  std::uint32_t max_kept = 0;
  int kept = 0;
  for (const StereoObservation& o : capped.out[1].observations) {
    if (o.track_id < f0.observations.size()) {
      max_kept = std::max(max_kept, o.track_id);
      ++kept;
    }
  }
  const std::uint64_t dropped = capped.totals[1].lk_cap_dropped - capped.totals[0].lk_cap_dropped;
  INFO(kept << " of " << f0.observations.size() << " tracked on, " << dropped << " without an attempt");
  CHECK(kept >= 3);
  REQUIRE(dropped > 0);
  // The dropped ones are the last of the previous order (the highest ids): all above max_kept.
  CHECK(f0.observations.size() - 1 - max_kept >= dropped);
  // The frame still has a full set of features: the freed cells are detected again.
  CHECK(capped.out[1].observations.size() > 40);
}

TEST_CASE("GIVEN a detection cell cap THEN the other cells wait for the next frames (round robin)") {
  Sequence s;
  for (int k = 0; k < 3; ++k) s.Add(0.0, 0.0);
  FrontendConfig cfg = SmallConfig();
  cfg.max_detect_cells = 10;  // of 10 x 8
  const Run r = RunSequence(s, cfg);
  const FrontendCounters& c = r.health.totals;
  CHECK(r.last[0].detect_cells == 10);
  CHECK(r.last[0].detected <= 10);
  CHECK(c.detect_cap_frames >= 2);
  CHECK(c.detect_cap_cells >= 70);  // frame 0: 80 empty cells, 10 searched
  CHECK(c.detect_cells_max == 10);
  // Frame 0 searched cells 0..9 (the first row), frame 1 starts at cell 10 (the second row).
  for (const StereoObservation& o : r.out[0].observations) CHECK(o.v_left < 33.0);
  int new_in_second_row = 0;
  for (const StereoObservation& o : r.out[1].observations) {
    if (o.track_id >= r.out[0].observations.size()) {
      CHECK(o.v_left >= 31.0);  // sub-pixel: within half a pixel of the cell
      CHECK(o.v_left < 65.0);
      ++new_in_second_row;
    }
  }
  CHECK(new_in_second_row > 3);
}

TEST_CASE("GIVEN a track cap THEN new features give way and the tracks come through") {
  const Sequence s = SteadyThenJump();
  FrontendConfig cfg = SmallConfig();
  cfg.max_tracks = 25;
  const Run r = RunSequence(s, cfg);
  for (const FrameObservations& o : r.out) CHECK(o.observations.size() <= 25);
  CHECK(r.out[1].observations.size() == 25);
  CHECK(r.health.totals.tracks_cap_frames >= 1);
  CHECK(r.health.totals.detect_cap_drops > 0);
  CHECK(r.last[1].tracked >= 20);  // the frame-0 features mostly track on
}

TEST_CASE("GIVEN a ZNCC cap THEN new features stay mono before tracked ones") {
  Sequence s;
  for (double su : {0.0, 2.0, 4.0}) s.Add(su, 0.0);
  FrontendConfig cfg = SmallConfig();
  cfg.max_zncc_evaluations = 4096;  // 21 full-range searches of 2 x 97
  const Run free_run = RunSequence(s, SmallConfig());
  const Run r = RunSequence(s, cfg);
  const FrontendCounters& c = r.health.totals;
  CHECK(c.zncc_cap_frames >= 1);
  CHECK(c.zncc_cap_mono > 0);
  CHECK(free_run.health.totals.zncc_cap_mono == 0);
  for (const FrameStats& f : r.last) CHECK(f.zncc_evaluations <= cfg.max_zncc_evaluations);
  CHECK(r.last[0].stereo < 40);
  CHECK(free_run.last[0].stereo > 40);
  // Frame 2: its tracked features (the frame-1 ones that were stereo) are searched first,
  // around their previous disparity (2 x 13 evaluations each); the new ones get what is left.
  int tracked = 0, tracked_stereo = 0, fresh = 0, fresh_stereo = 0;
  std::set<std::uint32_t> before;
  for (const StereoObservation& o : r.out[1].observations) before.insert(o.track_id);
  for (const StereoObservation& o : r.out[2].observations) {
    const bool was = before.count(o.track_id) > 0;
    (was ? tracked : fresh) += 1;
    if (o.stereo()) (was ? tracked_stereo : fresh_stereo) += 1;
  }
  INFO("tracked " << tracked_stereo << " / " << tracked << " stereo, new " << fresh_stereo << " / " << fresh);
  REQUIRE(tracked > 0);
  REQUIRE(fresh > 0);
  CHECK(r.totals[2].zncc_cap_mono > r.totals[1].zncc_cap_mono);  // the cap bound in frame 2
  CHECK(static_cast<double>(fresh_stereo) / fresh < static_cast<double>(tracked_stereo) / tracked);
}

TEST_CASE("GIVEN a RANSAC cap THEN the motion passes give way to the outlier rejection") {
  const Sequence s = SteadyThenJump();
  FrontendConfig cfg = SmallConfig();
  cfg.max_ransac_iterations = 16;
  const Run free_run = RunSequence(s, SmallConfig());
  const Run r = RunSequence(s, cfg);
  const FrontendCounters& c = r.health.totals;
  REQUIRE(free_run.health.totals.reprediction_runs >= 1);
  CHECK(c.ransac_cap_passes >= 1);   // the jump frame's re-prediction found no motion to use
  CHECK(c.ransac_cap_reduced >= 1);  // the rejection ran on 16 hypotheses
  CHECK(c.ransac_cap_frames >= 1);
  CHECK(c.ransac_runs >= 2);         // and still verified the steady frames
  CHECK(c.relocalisation_recovered == 0);
  for (const FrameStats& f : r.last) CHECK(f.ransac_iterations <= 16);
  CHECK(free_run.health.totals.ransac_cap_frames == 0);
}

TEST_CASE("out-of-range work caps are refused by Init with the key") {
  struct Case {
    void (*set)(FrontendConfig*);
    const char* key;
  };
  const Case cases[] = {
      {[](FrontendConfig* c) { c->max_tracks = 0; }, "max_tracks"},
      {[](FrontendConfig* c) { c->max_tracks = 301; }, "max_tracks"},
      {[](FrontendConfig* c) { c->max_lk_iterations = 87; }, "max_lk_iterations"},
      {[](FrontendConfig* c) { c->max_lk_iterations = 1000001; }, "max_lk_iterations"},
      {[](FrontendConfig* c) { c->max_detect_cells = 0; }, "max_detect_cells"},
      {[](FrontendConfig* c) { c->max_zncc_evaluations = 1023; }, "max_zncc_evaluations"},
      {[](FrontendConfig* c) { c->max_ransac_iterations = 193; }, "max_ransac_iterations"},
      {[](FrontendConfig* c) { c->max_ransac_iterations = 15; }, "max_ransac_iterations"},
  };
  for (const Case& k : cases) {
    FrontendConfig cfg;
    k.set(&cfg);
    StereoFrontend fe;
    const Status st = fe.Init(test::RectifiedCalibration(Sequence::kW, Sequence::kH, 300.0, 0.1), cfg);
    INFO(k.key << ": " << st.ToText().c_str);
    CHECK(st.code() == StatusCode::kOutOfRange);
    REQUIRE(st.key() != nullptr);
    CHECK(std::string(st.key()) == k.key);
  }
  // The LK cap's floor follows the LK configuration: one attempt at 3 levels is 66.
  FrontendConfig cfg = SmallConfig();
  cfg.max_lk_iterations = kAttempt;
  StereoFrontend fe;
  CHECK(fe.Init(test::RectifiedCalibration(Sequence::kW, Sequence::kH, 300.0, 0.1), cfg).ok());
}
