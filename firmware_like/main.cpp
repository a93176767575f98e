// swba_fw: the on-board program. Init (all allocation) -> Arm (devices on, heap forbidden)
// -> Run (trigger -> WaitPair -> front-end -> estimator -> pose out) -> Shutdown on
// Ctrl-C / SIGTERM, the end of a recording or --frames. Exit 0 after a clean stop;
// 2 for a bad command line or config (the message names the key and the allowed range);
// 1 when a device cannot be initialised.
//
//   swba_fw --config config/sim.yaml [--out DIR] [--frames N] [--mode fixed|marginalize] [--quiet]
//           [--record DIR]   also record the delivered pairs to an EuRoC folder (record.directory)
//   swba_fw --probe [DEVICE ...] [--config FILE]   what the cameras offer (formats, sizes,
//            rates, controls); the devices default to the config's linux.left/right_device,
//            else /dev/video0 and /dev/video1. Exit 0 when every device could be listed.
//   swba_fw --probe --config FILE --measure [N]   also stream the config's pair N frames
//            (default 40) and propose its pairing settings (drivers/linux/stream_timing.hpp).
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "drivers/linux/stream_timing.hpp"
#include "drivers/linux/v4l2_probe.hpp"
#include "firmware_like/app/app.hpp"
#include "firmware_like/app/run.hpp"

namespace {


swba::app::ConfigTree g_tree;
swba::app::App g_app;

int Usage() {
  std::fprintf(stderr,
               "usage: swba_fw --config FILE.yaml [--out DIR] [--frames N] [--mode fixed|marginalize] [--quiet]\n"
               "               [--record DIR]\n"
               "       swba_fw --probe [DEVICE ...] [--config FILE.yaml [--measure [N]]]\n"
               "  --config   the application config (config/sim.yaml, config/euroc.yaml, config/kitti.yaml, config/board.yaml)\n"
               "  --out      output folder (overrides output.directory)\n"
               "  --frames   stop after N frames (overrides loop.max_frames; 0 = until stopped)\n"
               "  --record   record the delivered pairs to DIR as an EuRoC folder while estimating\n"
               "             (overrides record.directory; swba_replay --euroc DIR plays it back)\n"
               "  --probe    list the formats, sizes, rates and controls of V4L2 devices (default: the\n"
               "             config's linux.left_device and linux.right_device, else /dev/video0 /dev/video1)\n"
               "  --measure  stream the config's pair N frames (default 40, 4..256), print its timing and\n"
               "             propose camera.* and linux.* pairing settings\n");
  return 2;
}

int Probe(const char* const* devices, int n) {
  int failed = 0;
  for (int i = 0; i < n; ++i) {
    const swba::Status s = swba::drivers::ProbeV4l2Device(devices[i], stdout);
    if (!s.ok()) {
      std::fprintf(stderr, "swba_fw: %s: cannot probe: %s%s%s\n", devices[i], s.key() ? s.key() : "",
                   s.key() ? ": " : "", s.message());
      ++failed;
    }
    std::fflush(stdout);
  }
  return failed == 0 ? 0 : 1;
}

// Streams the config's pair and prints its timing and the settings it suggests. 0 when the
// pair streamed, 1 when it did not.
int Measure(const swba::app::AppConfig& c, int frames) {
  swba::drivers::StreamTimingRequest q;
  const swba::app::LinuxBoardConfig& b = c.linux_board;
  q.left_device = b.left_device;
  q.right_device = b.right_device;
  q.format = b.pixel_format;
  q.width = c.width;
  q.height = c.height;
  q.fps = c.fps;
  q.frames = frames;
  q.buffers = b.v4l2_buffers;
  q.external_trigger = b.external_trigger;
  q.trigger_chip = b.trigger_chip;
  q.trigger_line = b.trigger_line;
  q.pulse_width_ns = static_cast<std::int64_t>(1000.0 * b.trigger_pulse_width_us);
  q.trigger_control_id = b.trigger_control_id;
  q.trigger_control_value = b.external_trigger ? b.trigger_control_external : b.trigger_control_free_running;
  static swba::drivers::StreamTimingSamples samples;  // 12 KiB: not on the stack
  const swba::Status s = swba::drivers::MeasureStreamTiming(q, &samples);
  if (!s.ok()) {
    std::fprintf(stderr, "swba_fw: --measure: %s%s%s\n", s.key() ? s.key() : "", s.key() ? ": " : "", s.message());
    return 1;
  }
  const swba::drivers::StreamTimingSummary summary = swba::drivers::SummariseStreamTiming(samples);
  swba::drivers::PrintStreamTiming(summary, swba::drivers::ProposeStreamSettings(summary), q, stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace swba;
  const char* config_path = nullptr;
  const char* out_dir = nullptr;
  const char* mode = nullptr;
  const char* record_dir = nullptr;
  long long frames = -1;
  bool quiet = false;
  bool probe = false;
  int measure = 0;
  const char* devices[8];
  int n_devices = 0;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strcmp(a, "--probe") == 0) {
      probe = true;
      while (i + 1 < argc && std::strncmp(argv[i + 1], "--", 2) != 0) {
        if (n_devices == 8) return Usage();
        devices[n_devices++] = argv[++i];
      }
      continue;
    }
    if (std::strcmp(a, "--measure") == 0) {
      measure = 40;
      if (i + 1 < argc && std::strncmp(argv[i + 1], "--", 2) != 0) measure = std::atoi(argv[++i]);
      if (measure < 4 || measure > swba::drivers::kMaxTimingFrames) return Usage();
      continue;
    }
    if (std::strcmp(a, "--config") == 0 && i + 1 < argc) config_path = argv[++i];
    else if (std::strcmp(a, "--out") == 0 && i + 1 < argc) out_dir = argv[++i];
    else if (std::strcmp(a, "--frames") == 0 && i + 1 < argc) frames = std::atoll(argv[++i]);
    else if (std::strcmp(a, "--mode") == 0 && i + 1 < argc) mode = argv[++i];
    else if (std::strcmp(a, "--record") == 0 && i + 1 < argc) record_dir = argv[++i];
    else if (std::strcmp(a, "--quiet") == 0) quiet = true;
    else return Usage();
  }
  if (measure > 0 && (!probe || config_path == nullptr || n_devices > 0)) return Usage();
  if (probe && config_path == nullptr) {
    if (n_devices == 0) {
      static const char* const kDefault[] = {"/dev/video0", "/dev/video1"};
      return Probe(kDefault, 2);
    }
    return Probe(devices, n_devices);
  }
  if (config_path == nullptr) return Usage();

  app::AppConfig config;
  app::ConfigError error;
  Status st = app::LoadConfig(config_path, &g_tree, &config, &error);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_fw: config error: %s\n", error.text);
    return 2;
  }
  if (probe) {
    if (n_devices > 0) return Probe(devices, n_devices);
    const char* const from_config[] = {config.linux_board.left_device, config.linux_board.right_device};
    const int rc = Probe(from_config, 2);
    return rc != 0 || measure == 0 ? rc : Measure(config, measure);
  }
  if (out_dir != nullptr) std::snprintf(config.output.directory, sizeof(config.output.directory), "%s", out_dir);
  if (record_dir != nullptr) std::snprintf(config.record.directory, sizeof(config.record.directory), "%s", record_dir);
  if (frames >= 0) config.loop.max_frames = static_cast<std::uint64_t>(frames);
  if (quiet) config.output.quiet = true;
  if (mode != nullptr) {
    if (std::strcmp(mode, "fixed") == 0) config.window.mode = WindowMode::kFixed;
    else if (std::strcmp(mode, "marginalize") == 0) config.window.mode = WindowMode::kMarginalize;
    else return Usage();
  }
  return app::RunApplication(&g_app, config, "swba_fw");
}
