// swba_replay: a recorded dataset through the very same loop as the board (swba_fw with
// board "replay"), as fast as possible or paced at the recording's rate, evaluated against
// its ground truth: ATE RMSE after SE(3) alignment, RPE, KITTI-style drift.
//
//   swba_replay --euroc DIR | --kitti DIR [--config F] [--mode marginalize|fixed]
//               [--out DIR] [--realtime] [--frames N] [--quiet]
// Without --config the defaults of the dataset kind apply (config/euroc.yaml and
// config/kitti.yaml show them). The last stdout line is one JSON object:
// {"frames", "keyframes", "path_length_m", "ate_rmse_m", "rpe_trans_pct", "drift_pct",
//  "frame_ms_p50", "frame_ms_p99", "frame_ms_max", "deadline_misses", "allocs_after_init", "mode", ...}
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "firmware_like/app/run.hpp"

namespace {

swba::app::ConfigTree g_tree;
swba::app::App g_app;

int Usage() {
  std::fprintf(stderr,
               "usage: swba_replay --euroc DIR | --kitti DIR [--config F] [--mode marginalize|fixed] [--out DIR]\n"
               "                   [--realtime] [--frames N] [--quiet]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace swba;
  const char* euroc = nullptr;
  const char* kitti = nullptr;
  const char* config_path = nullptr;
  const char* mode = nullptr;
  const char* out = nullptr;
  bool realtime = false, quiet = false;
  long long frames = -1;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--euroc") == 0 && i + 1 < argc) euroc = argv[++i];
    else if (std::strcmp(a, "--kitti") == 0 && i + 1 < argc) kitti = argv[++i];
    else if (std::strcmp(a, "--config") == 0 && i + 1 < argc) config_path = argv[++i];
    else if (std::strcmp(a, "--mode") == 0 && i + 1 < argc) mode = argv[++i];
    else if (std::strcmp(a, "--out") == 0 && i + 1 < argc) out = argv[++i];
    else if (std::strcmp(a, "--frames") == 0 && i + 1 < argc) frames = std::atoll(argv[++i]);
    else if (std::strcmp(a, "--realtime") == 0) realtime = true;
    else if (std::strcmp(a, "--quiet") == 0) quiet = true;
    else return Usage();
  }
  if ((euroc == nullptr) == (kitti == nullptr)) return Usage();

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
  if (out != nullptr) std::snprintf(config.output.directory, sizeof(config.output.directory), "%s", out);
  if (realtime) config.loop.realtime = true;
  if (quiet) config.output.quiet = true;
  if (frames >= 0) config.loop.max_frames = static_cast<std::uint64_t>(frames);
  if (mode != nullptr) {
    if (std::strcmp(mode, "fixed") == 0) config.window.mode = WindowMode::kFixed;
    else if (std::strcmp(mode, "marginalize") == 0) config.window.mode = WindowMode::kMarginalize;
    else return Usage();
  }
  // As fast as possible means no frame is ever late: only --realtime drops frames.
  if (!config.loop.realtime) config.loop.drop_late_frames = false;
  return app::RunApplication(&g_app, config, "swba_replay");
}
