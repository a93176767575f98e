// The App's observation hook (instrumentation for the soak, docs/soak.md): NaN/inf written
// into the front-end's output before the estimator sees it are rejected one by one and
// counted, and neither the published pose nor the estimator's state ever holds a NaN.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "firmware_like/app/app.hpp"
#include "app_run.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::app;

namespace {


struct Tamper {
  std::uint64_t frames = 0, tampered = 0, frames_tampered = 0;
  std::uint64_t nonfinite_poses = 0, nonfinite_state = 0;
};

void TamperEveryThird(void* ctx, FrameObservations* obs) {
  auto* t = static_cast<Tamper*>(ctx);
  if (t->frames++ % 3 != 0 || obs->observations.size() < 4) return;
  ++t->frames_tampered;
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  obs->observations[0].u_left = nan;
  obs->observations[1].v_left = inf;
  obs->observations[2].u_right = inf;  // a NaN there is the mono convention; inf is an error
  obs->observations[3].u_left = -inf;
  t->tampered += 4;
}

void CheckFinite(void* ctx, App& app, const FrameRecord& r) {
  auto* t = static_cast<Tamper*>(ctx);
  if (!r.T_wc.Matrix().allFinite()) ++t->nonfinite_poses;
  t->nonfinite_state += app.estimator().NonFiniteStateValues();
}

}  // namespace

TEST_CASE("GIVEN NaN/inf written into observations by the hook THEN the estimator rejects each one, counted, and stays finite") {
  auto app = std::make_unique<App>();
  AppConfig c;
  c.board = BoardKind::kSim;
  c.loop.max_frames = swba::test::Frames(300, 50, 30);
  c.loop.deterministic = true;
  c.loop.health_period_s = c.loop.progress_period_s = 0.0;
  c.output.quiet = true;
  c.output.record_capacity = 1000;
  std::snprintf(c.output.directory, sizeof(c.output.directory), "%s", "test_app_out/tamper");
  Tamper t;
  app->SetObservationHook(TamperEveryThird, &t);
  app->SetFrameHook(CheckFinite, &t);
  CHECK(test::RunApp(*app, c) == RunEnd::kMaxFrames);
  CHECK(t.frames_tampered >= c.loop.max_frames / 3);
  CHECK(app->estimator_health().rejected_nonfinite == t.tampered);
  CHECK(t.nonfinite_poses == 0);
  CHECK(t.nonfinite_state == 0);
  CHECK(app->allocations_after_init() == 0);
  // Four bad observations out of ~100 a frame do not cost the tracking.
  const FrameRecord* r = app->records();
  CHECK(r[app->record_count() - 1].quality == FrameQuality::kGood);
}
