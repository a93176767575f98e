// swba_timing's engine in --quick mode and the generated memory budget: the figures are
// all there and the operation-count bounds cover every measured case. No timing
// assertions (timings are what the tool measures, on a machine shared with other jobs).
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "memory_budget.hpp"
#include "op_model.hpp"
#include "test_support.hpp"
#include "timing_run.hpp"

using namespace swba;

namespace {
std::string Source(const std::string& rel) { return std::string(SWBA_SOURCE_DIR) + "/" + rel; }
std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
}  // namespace

TEST_CASE("swba_timing: target files parse") {
  for (const char* f : {"host", "cortex-a72-1.5ghz", "cortex-a53-1.2ghz"}) {
    timing::Target t;
    std::string error;
    INFO(f);
    REQUIRE(timing::LoadTarget(Source("config/targets/") + f + ".txt", &t, &error));
    CHECK(error.empty());
    CHECK(t.name == f);
    if (t.name != "host") {
      CHECK(t.clock_hz > 0.0);
      CHECK(t.flops_per_s > 0.0);
      CHECK(t.pixel_ops_per_s > 0.0);
      CHECK(t.mem_bytes_per_s > 0.0);
    }
  }
  timing::Target t;
  std::string error;
  CHECK_FALSE(timing::LoadTarget(Source("config/targets/does-not-exist.txt"), &t, &error));
  CHECK_FALSE(error.empty());
}

TEST_CASE("swba_timing: quick run reports every stage and the bounds cover the cases") {
  timing::RunOptions o;
  o.quick = true;
  o.verbose = false;
  o.frontend_frames = 16;
  o.tracking_solves = 20;
  o.ba_solves = 4;
  o.marginalizations = 20;
  o.window_frames = 12;
#ifdef SWBA_TEST_EMULATED
  o.emulated = true;
#endif
  std::string error;
  REQUIRE(timing::LoadTarget(Source("config/targets/cortex-a72-1.5ghz.txt"), &o.target, &error));
  const timing::Report r = timing::Run(o);
  CHECK(r.host_flops_per_s > 0.0);
  CHECK(r.host_pixel_ops_per_s > 0.0);
  CHECK(r.host_mem_bytes_per_s > 0.0);
  // Every calibration kernel ran and measured a cost per unit.
  REQUIRE(r.kernels.size() == 13);
  for (const timing::KernelResult& k : r.kernels) {
    INFO(k.name);
    CHECK(k.reps > 0);
    CHECK(k.median > 0.0);
    CHECK(k.upper >= k.median);
    CHECK(k.worst >= k.upper);
  }
  const std::set<std::string> expected = {"fe_rectify", "fe_pyramid", "fe_track", "fe_detect",
                                          "fe_match", "fe_reject", "fe_total", "tracking",
                                          "window_ba", "marginalization", "estimator_keyframe"};
  std::set<std::string> seen;
  for (const timing::StageResult& s : r.stages) {
    INFO(s.name);
    seen.insert(s.name);
    CHECK(!s.ms.empty());
    CHECK(s.wall_ms.size() == s.ms.size());
    CHECK(s.switched.size() == s.ms.size());
    CHECK((s.kind == "f64" || s.kind == "int" || s.kind == "mem"));
    CHECK(!s.model.empty());
    CHECK(s.clean_max_ms <= s.max_ms);
    CHECK(s.work.size() == s.ms.size());
    // The checked worst case is a median of repeats: within the samples' range.
    CHECK(s.worst_ms <= s.max_ms);
    CHECK(s.worst_ms > 0.0);
    CHECK(s.work_classes > 0);
    CHECK(s.max_ms >= s.p999_ms);
    CHECK(s.p999_ms >= s.p50_ms);
    CHECK(s.bound_ms > 0.0);
    CHECK(s.target_ms > 0.0);
    if (s.name != "fe_total") CHECK(s.bound_ops > 0.0);
    // The capacity bound covers the operation count of every case that was run.
    if (s.case_ops_max >= 0.0) CHECK(s.case_ops_max <= s.bound_ops);
  }
  CHECK(seen == expected);
  // The front-end's bounds come from the work caps: never above the capacities' alone.
  for (const timing::StageResult& s : r.stages) {
    if (s.name.rfind("fe_", 0) != 0) continue;
    INFO(s.name);
    CHECK(s.uncapped_bound_ms > 0.0);
    CHECK(s.bound_ms <= s.uncapped_bound_ms * (1.0 + 1e-12));
  }
  // Cases whose op count is observable: the window BA, tracking, marginalization.
  int counted = 0;
  for (const timing::StageResult& s : r.stages) counted += s.case_ops_max > 0.0 ? 1 : 0;
  CHECK(counted >= 3);
  CHECK(r.frame_bound_ms > 0.0);
  // The validity verdict is exactly "max <= bound <= 2 max" for every stage and the frame,
  // and an invalid bound is said loudly in the report.
  bool valid = true;
  for (const timing::StageResult& s : r.stages) {
    if (s.worst_ms > 0.0 && (s.bound_ms < s.worst_ms || s.bound_ms > 2.0 * s.worst_ms)) valid = false;
  }
  const double fr = r.frame_bound_ms / r.frame_measured_max_ms;
  if (fr < 1.0 || fr > 2.0) valid = false;
  CHECK(r.bounds_valid == valid);
  // Projecting the finished run onto its own target gives the run's own figure.
  const timing::Projection p = timing::ProjectOnto(r, o.target);
  CHECK(p.frame_ms == Approx(r.frame_target_ms).epsilon(1e-9));
  CHECK(p.name == r.target.name);
  CHECK(p.uncapped_frame_ms >= p.frame_ms);
  CHECK(r.frame_target_ms > 0.0);
  // The JSON line: one object with the figures.
  REQUIRE(!r.json.empty());
  CHECK(r.json.front() == '{');
  CHECK(r.json.back() == '}');
  CHECK(r.json.find('\n') == std::string::npos);
  for (const char* key : {"\"host_flops_per_s\"", "\"target\"", "\"budget_ms\"", "\"stages\"",
                          "\"p50_ms\"", "\"p999_ms\"", "\"max_ms\"", "\"bound_ops\"", "\"bound_ms\"",
                          "\"bound_over_max\"", "\"target_ms\"", "\"wall_max_ms\"", "\"kernels\"", "\"frame\"", "\"margin_ms\"",
                          "\"verdict\"", "\"uncapped_bound_ms\"", "\"uncapped_fe_bound_ms\""}) {
    INFO(key);
    CHECK(r.json.find(key) != std::string::npos);
  }
  const std::string table = timing::FormatReport(r);
  CHECK(table.find("estimator_keyframe") != std::string::npos);
  CHECK((table.find("BOUND VIOLATED") != std::string::npos) == !r.bounds_valid);
  CHECK(r.json.find(r.bounds_valid ? "\"bounds_valid\":true" : "\"bounds_valid\":false") != std::string::npos);
#ifdef SWBA_TEST_EMULATED
  CHECK(table.find("EMULATED") != std::string::npos);
  CHECK(r.json.find("\"verdict\":\"N/A\"") != std::string::npos);
#endif
}

TEST_CASE("swba_timing: the front-end's work counts are the caps where they are lower") {
  timing::FrontendCapacity c;  // 752x480, 4 levels, 300 features, 10 iterations, 96 px
  // At the capacities: 300 tracks x 5 full-depth calls; every pixel through FAST and 9 per
  // cell; 300 full-range matches; 64 hypotheses.
  CHECK(timing::TrackLkCalls(c) == Approx(1500.0));
  CHECK(timing::DetectUnits(c) == Approx(752.0 * 480.0 + 24 * 15 * 9));
  CHECK(timing::MatchCalls(c) == Approx(300.0));
  CHECK(timing::RejectHypotheses(c) == Approx(64.0));
  CHECK(timing::MotionHypotheses(c) == Approx(128.0));
  // Caps above the capacities' counts change nothing (but relocalisation's matches count).
  c.lk_cap = 1e6;
  c.detect_cells_cap = 4096;
  c.ransac_cap = 192;
  CHECK(timing::TrackLkCalls(c) == Approx(1500.0));
  CHECK(timing::DetectUnits(c) == Approx(752.0 * 480.0 + 24 * 15 * 9));
  CHECK(timing::RejectHypotheses(c) == Approx(64.0));
  c.zncc_cap = 1e6;
  CHECK(timing::MatchCalls(c) == Approx(600.0));
  // Binding caps: 8800 LK iterations are 200 full-depth calls of 4 x (1 + 10); 10 cells of
  // 32 x 32 px; 19200 evaluations are 100 full-range matches of 2 x 96; 16 hypotheses.
  c.lk_cap = 8800;
  c.detect_cells_cap = 10;
  c.zncc_cap = 19200;
  c.ransac_cap = 16;
  CHECK(timing::LkCallUnits(c) == Approx(44.0));
  CHECK(timing::TrackLkCalls(c) == Approx(200.0));
  CHECK(timing::DetectUnits(c) == Approx(10 * 32 * 32 + 10 * 9));
  CHECK(timing::MatchCalls(c) == Approx(100.0));
  CHECK(timing::RejectHypotheses(c) == Approx(16.0));
  CHECK(timing::MotionHypotheses(c) == Approx(0.0));
  CHECK(timing::RejectFlops(300, 0, 16) < timing::RejectFlops(300, 0));
}

TEST_CASE("memory budget: docs/memory_budget.md holds the generated table") {
#ifdef SWBA_TEST_EMULATED
  // The doc is the host build's table (x86-64-v3: Eigen aligns to 32 bytes); other targets
  // differ by alignment padding. Print this target's table, check only on the host.
  std::printf("%s", memory_budget::MarkdownTable().c_str());
  std::printf("SWBA-SKIP: the doc holds the host build's table; this target's table is printed above\n");
  return;
#endif
  const std::string doc = ReadFile(Source("docs/memory_budget.md"));
  const std::string generated = memory_budget::MarkdownTable();
  std::printf("%s", generated.c_str());
  INFO("regenerate: build/bin/swba_memory_budget --update docs/memory_budget.md");
  CHECK(memory_budget::ExtractTable(doc) == generated);
}
