// swba_replay: a recorded dataset through the very same loop as the board (swba_fw with
// board "replay"), as fast as possible or paced at the recording's rate, evaluated against
// its ground truth: ATE RMSE after SE(3) alignment, RPE, KITTI-style drift.
//
//   swba_replay --euroc DIR | --kitti DIR [--config F] [--mode marginalize|fixed]
//               [--out DIR] [--realtime] [--deterministic] [--frames N] [--quiet]
//               [--stride K] [--start N] [--reverse | --palindrome] [--gain G]
// Without --config the defaults of the dataset kind apply (config/euroc.yaml and
// config/kitti.yaml show them). The playback options (drivers/replay/playback.hpp) play a
// subset of the recording in another order, or brighter/darker; bad values exit 2 with the
// option and its accepted range (replay_options.hpp). The last stdout line is one JSON object:
// {"frames", "keyframes", "path_length_m", "ate_rmse_m", "rpe_trans_pct", "drift_pct",
//  "t_err_pct", "r_err_deg_per_100m" (null until the path has a 100 m segment),
//  "frame_ms_p50", "frame_ms_p99", "frame_ms_max", "deadline_misses", "allocs_after_init", "mode", ...,
//  "closure_pct", "step_ratio_mean", "step_ratio_median", "step_rot_err_mean_deg", "playback": {...}}
#include <cstdio>
#include <cstring>
#include <memory>
#include <new>
#include <string>

#include "drivers/replay/dataset_replay.hpp"
#include "firmware_like/app/run.hpp"
#include "replay_options.hpp"

namespace {

swba::app::ConfigTree g_tree;
swba::app::App g_app;

int Fail(const std::string& message) {
  std::fprintf(stderr, "swba_replay: %s\n%s", message.c_str(), swba::tools::ReplayUsage());
  return 2;
}

// --start/--stride against the clip itself: opens the recording's index (no image is
// decoded). A folder that cannot be opened is left to the run, which reports it.
int CheckAgainstClip(const swba::app::AppConfig& config, const swba::drivers::PlaybackConfig& playback) {
  if (playback.stride == 1 && playback.start == 0) return 0;
  swba::drivers::ReplayConfig rc;
  rc.kind = config.replay.kitti ? swba::drivers::DatasetKind::kKitti : swba::drivers::DatasetKind::kEuroc;
  rc.root = config.replay.root;
  rc.kitti_rate_hz = config.replay.kitti_rate_hz;
  auto probe = std::unique_ptr<swba::drivers::DatasetReplay>(new (std::nothrow) swba::drivers::DatasetReplay(rc));
  if (probe == nullptr || !probe->Open().ok()) return 0;
  std::string error;
  return swba::tools::CheckPlaybackAgainstClip(playback, probe->pair_count(), &error) == 0 ? 0 : Fail(error);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace swba;
  tools::ReplayOptions opt;
  std::string bad_option;
  if (tools::ParseReplayOptions(argc, argv, &opt, &bad_option) != 0) return Fail(bad_option);
  const char* euroc = opt.euroc;
  const char* kitti = opt.kitti;
  const char* config_path = opt.config_path;

  app::AppConfig config;
  config.board = app::BoardKind::kReplay;
  config.replay.kitti = kitti != nullptr;
  if (kitti != nullptr) {
    config.fps = 10.0;
    config.width = 1226;
    config.height = 370;
    config.window.max_depth_m = 120.0;
  }
  config.loop.health_period_s = 0.0;
  config.loop.progress_period_s = 1.0;
  std::snprintf(config.output.directory, sizeof(config.output.directory), "%s",
                kitti != nullptr ? "out/kitti" : "out/euroc");
  if (config_path != nullptr) {
    app::ConfigError error;
    if (!app::LoadConfig(config_path, &g_tree, &config, &error).ok()) {
      std::fprintf(stderr, "swba_replay: config error: %s\n", error.text);
      return 2;
    }
    if (config.board != app::BoardKind::kReplay) {
      std::fprintf(stderr, "swba_replay: %s: board must be 'replay'\n", config_path);
      return 2;
    }
  }
  config.replay.kitti = kitti != nullptr;
  std::snprintf(config.replay.root, sizeof(config.replay.root), "%s", kitti != nullptr ? kitti : euroc);
  if (opt.out != nullptr) std::snprintf(config.output.directory, sizeof(config.output.directory), "%s", opt.out);
  if (opt.realtime) config.loop.realtime = true;
  if (opt.quiet) config.output.quiet = true;
  if (opt.deterministic) config.loop.deterministic = true;
  if (opt.frames >= 0) config.loop.max_frames = static_cast<std::uint64_t>(opt.frames);
  if (opt.mode != nullptr) {
    config.window.mode = std::strcmp(opt.mode, "fixed") == 0 ? WindowMode::kFixed : WindowMode::kMarginalize;
  }
  config.replay.stride = opt.playback.stride;
  config.replay.start = opt.playback.start;
  config.replay.order = static_cast<int>(opt.playback.order);
  config.replay.gain = opt.playback.gain;
  if (CheckAgainstClip(config, opt.playback) != 0) return 2;
  // As fast as possible means no frame is ever late: only --realtime drops frames.
  if (!config.loop.realtime) config.loop.drop_late_frames = false;
  return app::RunApplication(&g_app, config, "swba_replay");
}
