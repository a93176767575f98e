// Fuzz target: the on-board program's YAML config (firmware_like/app/config: LoadConfig, the
// cv::FileStorage reader behind it, and ResolveCalibration for an inline calibration).
// Input: the text of a config file. Invariants: an accepted config has every value inside
// the range ParseConfig documents (docs/configuration.md); every refusal carries an error
// text; a refused file leaves the output untouched; an accepted inline calibration validates.
#include <cmath>

#include "estimator/core/capacities.hpp"
#include "estimator/frontend/image_ops.hpp"
#include "firmware_like/app/config.hpp"
#include "fuzz_util.hpp"

namespace {

using swba::app::AppConfig;

bool In(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

void CheckRanges(const AppConfig& c) {
  FUZZ_CHECK(c.width >= 64 && c.width <= 4096 && c.height >= 64 && c.height <= 4096, "size %dx%d", c.width,
             c.height);
  FUZZ_CHECK(In(c.fps, 1.0, 200.0), "fps %g", c.fps);
  const swba::WindowConfig& w = c.window;
  FUZZ_CHECK(w.max_keyframes >= 3 && w.max_keyframes <= swba::kMaxKeyframes, "max_keyframes %u", w.max_keyframes);
  FUZZ_CHECK(w.max_landmarks >= 16 && w.max_landmarks <= swba::kMaxLandmarks, "max_landmarks %u", w.max_landmarks);
  FUZZ_CHECK(In(w.sigma_px, 0.01, 100.0) && In(w.loss.scale, 0.01, 100.0), "sigma/loss scale");
  FUZZ_CHECK(In(w.chi2_stereo, 0.1, 1000.0) && In(w.chi2_mono, 0.1, 1000.0), "chi2 gates");
  FUZZ_CHECK(In(w.min_tracked_ratio, 0.0, 1.0) && In(w.min_parallax_px, 0.0, 1000.0), "keyframe rule");
  FUZZ_CHECK(w.max_frame_gap >= 1 && w.max_frame_gap <= 10000, "max_frame_gap %u", w.max_frame_gap);
  FUZZ_CHECK(w.min_tracked >= 3 && w.min_tracked <= swba::kMaxFeatures, "min_tracked %u", w.min_tracked);
  FUZZ_CHECK(In(w.min_depth_m, 0.01, 1000.0) && In(w.max_depth_m, 0.1, 10000.0) && w.min_depth_m < w.max_depth_m,
             "depth range [%g, %g]", w.min_depth_m, w.max_depth_m);
  FUZZ_CHECK(In(w.motion_sigma_t, 1e-4, 100.0) && In(w.motion_sigma_r, 1e-4, 100.0), "motion sigmas");
  FUZZ_CHECK(w.tracking_iterations >= 1 && w.tracking_iterations <= 100, "tracking_iterations");
  FUZZ_CHECK(w.window_solver.max_iterations >= 1 && w.window_solver.max_iterations <= 100, "solver iterations");
  FUZZ_CHECK(w.Validate().ok(), "an accepted window config must validate");
  const swba::frontend::FrontendConfig& f = c.frontend;
  FUZZ_CHECK(f.grid_cell_px >= 8 && f.grid_cell_px <= 256 && f.fast_threshold >= 1 && f.fast_threshold <= 255,
             "frontend grid/threshold");
  FUZZ_CHECK(f.pyramid_levels >= 1 && f.pyramid_levels <= swba::frontend::kMaxPyramidLevels, "pyramid levels %d",
             f.pyramid_levels);
  FUZZ_CHECK(f.stereo.max_disparity_px >= 8 && f.stereo.max_disparity_px <= 512, "max disparity");
  FUZZ_CHECK(In(f.ransac_threshold_px, 0.1, 50.0), "ransac threshold");
  const swba::app::LoopConfig& l = c.loop;
  FUZZ_CHECK(l.max_frames <= 1000000000000ull, "max_frames");
  FUZZ_CHECK(In(l.budget_ms, 0.0, 10000.0) && In(l.solver_reserve_ms, 0.0, 1000.0) &&
                 In(l.wait_timeout_ms, 1.0, 10000.0),
             "loop times");
  FUZZ_CHECK(In(l.health_period_s, 0.0, 3600.0) && In(l.progress_period_s, 0.0, 3600.0), "loop periods");
  FUZZ_CHECK(l.reinit_after_degraded >= 1 && l.reinit_after_degraded <= 1000000, "reinit_after_degraded");
  FUZZ_CHECK(l.realtime_priority >= 0 && l.realtime_priority <= 99, "realtime_priority");
  FUZZ_CHECK(l.max_consecutive_errors >= 1 && l.max_consecutive_errors <= 1000000, "max_consecutive_errors");
  FUZZ_CHECK(In(c.BudgetMs(), 0.0, 10000.0) && c.BudgetMs() > 0.0, "budget %g ms", c.BudgetMs());
  FUZZ_CHECK(c.output.record_capacity <= 10000000u, "record_capacity");
  const swba::app::SimBoardConfig& s = c.sim;
  FUZZ_CHECK(s.scenario >= 0 && s.scenario <= 4 && s.noise_amplitude >= 0 && s.noise_amplitude <= 64, "sim");
  for (double p : {s.drop_left, s.drop_right, s.drop_both, s.missed_pulse, s.duplicate_buffer, s.black_frame,
                   s.timestamp_jump}) {
    FUZZ_CHECK(In(p, 0.0, 1.0), "a fault probability %g", p);
  }
  FUZZ_CHECK(s.timestamp_jitter_ns >= 0 && s.timestamp_jitter_ns <= 10000000, "jitter");
  FUZZ_CHECK(s.vanish_at_pulse >= -1 && s.vanish_pulses >= 0 && s.kidnap_at_frame >= -1, "sim events");
  FUZZ_CHECK(In(s.kidnap_jump_s, -1e6, 1e6), "kidnap jump");
  FUZZ_CHECK(In(c.replay.kitti_rate_hz, 0.1, 1000.0), "kitti rate");
  FUZZ_CHECK(c.board != swba::app::BoardKind::kReplay || c.replay.root[0] != '\0', "replay without a root");
  const swba::app::LinuxBoardConfig& b = c.linux_board;
  FUZZ_CHECK(b.trigger_line <= 4095 && b.v4l2_buffers >= 2 && b.v4l2_buffers <= 32 && b.trigger_priority >= 0 &&
                 b.trigger_priority <= 99,
             "linux board");
  using swba::fuzz::Terminated;
  FUZZ_CHECK(Terminated(c.calibration.file) && Terminated(c.calibration.file_right) &&
                 Terminated(c.output.directory) && Terminated(c.replay.root) && Terminated(c.replay.ground_truth) &&
                 Terminated(b.left_device) && Terminated(b.right_device) && Terminated(b.trigger_chip),
             "a path field is not NUL-terminated");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using swba::fuzz::Terminated;
  static swba::app::ConfigTree tree;  // large (ConfigTree::kMaxEntries entries): not on the stack
  static swba::app::ConfigTree scratch;
  static const std::string path = swba::fuzz::TempPath("config.yaml");
  swba::fuzz::WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));

  AppConfig config;
  config.fps = 33.0;  // a marker: a refused file must leave the output untouched
  swba::app::ConfigError error;
  const swba::Status s = swba::app::LoadConfig(path.c_str(), &tree, &config, &error);
  FUZZ_CHECK(tree.size() <= swba::app::ConfigTree::kMaxEntries, "tree holds %zu entries", tree.size());
  for (std::size_t i = 0; i < tree.size(); ++i) {
    const swba::app::ConfigEntry& e = tree.entry(i);
    FUZZ_CHECK(Terminated(e.key) && Terminated(e.text) && e.count <= swba::app::ConfigEntry::kMaxNumbers,
               "entry %zu malformed", i);
  }
  FUZZ_CHECK(Terminated(error.text), "error text not terminated");
  if (!s.ok()) {
    swba::fuzz::Note("refused: %s", error.text);
    FUZZ_CHECK(error.text[0] != '\0', "refused (%s) without an error text", s.message());
    FUZZ_CHECK(config.fps == 33.0, "a refused file changed the output");
    return 0;
  }
  CheckRanges(config);
  swba::fuzz::Note("accepted: board %s, %dx%d at %g Hz", swba::app::BoardName(config.board), config.width,
                   config.height, config.fps);
  if (config.calibration.source == swba::app::CalibrationSource::kInline) {
    swba::app::ConfigError cal_error;
    const swba::Status r = swba::app::ResolveCalibration(&config, &scratch, &cal_error);
    if (r.ok()) {
      const swba::StereoCalibration& c = config.calibration.inline_calibration;
      FUZZ_CHECK(c.Validate().ok(), "a resolved inline calibration must validate");
      FUZZ_CHECK(c.Baseline() > 1e-3 && c.Baseline() <= 10.0, "baseline %g", c.Baseline());
    } else {
      FUZZ_CHECK(cal_error.text[0] != '\0' || r.message()[0] != '\0', "calibration refused without a message");
    }
  }
  return 0;
}
