// swba_replay: a recorded dataset through the very same loop as the board (swba_fw with
// board "replay"), as fast as possible or paced at the recording's rate, evaluated against
// its ground truth: ATE RMSE after SE(3) alignment, RPE, KITTI-style drift.
//
//   swba_replay --euroc DIR | --kitti DIR | --rosbag FILE --left TOPIC --right TOPIC
//               [--config F] [--mode marginalize|fixed]
//               [--out DIR] [--realtime] [--deterministic] [--frames N] [--quiet]
//               [--stride K] [--start N] [--reverse | --palindrome] [--gain G]
// Without --config the defaults of the dataset kind apply (config/euroc.yaml and
// config/kitti.yaml show them). A ROS bag is read once at start-up into an unlinked frame
// spool in $TMPDIR (rosbag_spool.hpp: 2 x width x height bytes per pair), which the replay
// board then plays like a dataset folder; the bag carries no calibration, so --config must
// give one. Builds without librosbag-storage-dev answer --rosbag with exit code 2. The
// playback options (drivers/replay/playback.hpp) play a subset of the recording in another
// order, or brighter/darker; bad values exit 2 with the option and its accepted range
// (replay_options.hpp). The last stdout line is one JSON object:
// {"frames", "keyframes", "path_length_m", "ate_rmse_m", "rpe_trans_pct", "drift_pct",
//  "t_err_pct", "r_err_deg_per_100m" (null until the path has a 100 m segment),
//  "frame_ms_p50", "frame_ms_p99", "frame_ms_max", "deadline_misses", "allocs_after_init", "mode", ...,
//  "closure_pct", "step_ratio_mean", "step_ratio_median", "step_rot_err_mean_deg", "playback": {...}}
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <string>

#include "drivers/replay/dataset_replay.hpp"
#include "firmware_like/app/run.hpp"
#include "replay_options.hpp"
#if defined(SWBA_HAVE_ROSBAG)
#include "rosbag_spool.hpp"
#endif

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
  rc.kind = config.replay.spool   ? swba::drivers::DatasetKind::kSpool
            : config.replay.kitti ? swba::drivers::DatasetKind::kKitti
                                  : swba::drivers::DatasetKind::kEuroc;
  rc.root = config.replay.root;
  rc.kitti_rate_hz = config.replay.kitti_rate_hz;
  auto probe = std::unique_ptr<swba::drivers::DatasetReplay>(new (std::nothrow) swba::drivers::DatasetReplay(rc));
  if (probe == nullptr || !probe->Open().ok()) return 0;
  std::string error;
  return swba::tools::CheckPlaybackAgainstClip(playback, probe->pair_count(), &error) == 0 ? 0 : Fail(error);
}

// --rosbag: the bag's image topics into an unlinked frame spool; the replay board opens it
// as /proc/self/fd/N. Returns 0, 1 when the bag cannot be used, 2 on a build without it.
int PrepareRosbag(const swba::tools::ReplayOptions& opt, swba::app::AppConfig* config, int* spool_fd) {
#if defined(SWBA_HAVE_ROSBAG)
  const char* tmp = std::getenv("TMPDIR");
  std::string name = std::string(tmp != nullptr && tmp[0] != '\0' ? tmp : "/tmp") + "/swba_rosbag_XXXXXX";
  const int fd = mkstemp(&name[0]);
  if (fd < 0) {
    std::fprintf(stderr, "swba_replay: cannot create the frame spool %s: %s\n", name.c_str(), std::strerror(errno));
    return 1;
  }
  (void)unlink(name.c_str());  // the open descriptor keeps it until the process ends
  *spool_fd = fd;
  swba::tools::RosbagSpoolOptions o;
  o.path = opt.rosbag;
  o.topics[0] = opt.left_topic;
  o.topics[1] = opt.right_topic;
  o.pair_tolerance_ns = swba::drivers::ReplayConfig{}.pair_tolerance_ns;
  swba::tools::RosbagSpoolReport report;
  std::string error;
  const bool ok = swba::tools::WriteRosbagSpool(o, fd, &report, &error);
  for (const std::string& p : report.problems) {
    std::fprintf(stderr, "swba_replay: rosbag %s: %s\n", opt.rosbag, p.c_str());
  }
  const std::uint64_t unreadable = report.side[0].unreadable + report.side[1].unreadable;
  if (unreadable > report.problems.size()) {
    std::fprintf(stderr, "swba_replay: rosbag %s: %llu more unreadable messages not listed\n", opt.rosbag,
                 static_cast<unsigned long long>(unreadable - report.problems.size()));
  }
  if (!ok) {
    std::fprintf(stderr, "swba_replay: rosbag %s: %s\n", opt.rosbag, error.c_str());
    return 1;
  }
  const std::string summary = swba::tools::RosbagSummary(report, o.pair_tolerance_ns);
  std::printf("swba_replay: rosbag %s: %s\n", opt.rosbag, summary.c_str());
  std::fflush(stdout);
  std::snprintf(config->replay.root, sizeof(config->replay.root), "/proc/self/fd/%d", fd);
  std::snprintf(config->replay.source, sizeof(config->replay.source), "%s (%s, %s)", opt.rosbag,
                report.side[0].topic.c_str(), report.side[1].topic.c_str());
  config->replay.spool = true;
  return 0;
#else
  (void)opt;
  (void)config;
  (void)spool_fd;
  std::fprintf(stderr,
               "swba_replay: --rosbag: this build has no ROS bag support: librosbag-storage-dev and "
               "libsensor-msgs-dev were not found when it was configured (tools/install_deps.sh host installs "
               "them; then configure again)\n");
  return 2;
#endif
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
                kitti != nullptr ? "out/kitti" : opt.rosbag != nullptr ? "out/rosbag" : "out/euroc");
  // A config file need not name replay.root: the command line gives it.
  std::snprintf(config.replay.root, sizeof(config.replay.root), "%s",
                kitti != nullptr ? kitti : euroc != nullptr ? euroc : opt.rosbag);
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
  std::snprintf(config.replay.root, sizeof(config.replay.root), "%s",
                kitti != nullptr ? kitti : euroc != nullptr ? euroc : "");  // --rosbag: set by PrepareRosbag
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
  int spool_fd = -1;
  if (opt.rosbag != nullptr) {
#if defined(SWBA_HAVE_ROSBAG)
    if (config.calibration.source == app::CalibrationSource::kBoard) {
      return Fail("--rosbag needs --config F with calibration.source inline, kalibr, euroc or kitti "
                  "(a ROS bag carries no stereo calibration)");
    }
#endif
    const int rc = PrepareRosbag(opt, &config, &spool_fd);
    if (rc != 0) {
      if (spool_fd >= 0) close(spool_fd);
      return rc;
    }
  }
  if (CheckAgainstClip(config, opt.playback) != 0) return 2;
  // As fast as possible means no frame is ever late: only --realtime drops frames.
  if (!config.loop.realtime) config.loop.drop_late_frames = false;
  const int rc = app::RunApplication(&g_app, config, "swba_replay");
  if (spool_fd >= 0) close(spool_fd);
  return rc;
}
