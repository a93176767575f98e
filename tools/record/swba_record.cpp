// swba_record: the configured board's stereo pairs to an EuRoC ASL folder, without
// estimating (firmware_like/app/recorder.hpp; swba_fw --record records while estimating).
//
//   swba_record --config config/sim.yaml --out DIR [--frames N] [--queue-slots K] [--png none|fast|small] [--quiet]
//
// Board sim or linux (replay works too: it re-records a dataset). Until N pairs (0: until
// SIGINT/SIGTERM or the data's end). On a virtual-clock board (sim) every pair is recorded
// (the loop waits for a free slot); on a live rig a full queue drops the oldest pair,
// counted. `swba_replay --euroc DIR` plays the folder back. The last stdout line is one JSON
// object: {"pairs", "written", "dropped_oldest", "not_recorded", "out_of_order", "ended",
// "recording", "allocs_after_start"}. Exit 0 after a clean stop (also after a signal); 1
// when the board or the folder cannot be opened; 2 for a bad command line or config; 3
// when a write failure (disk full, I/O error) ended the recording early (the folder still
// replays up to its last complete pair).
#include <signal.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

#include "firmware_like/app/board.hpp"
#include "firmware_like/app/config.hpp"
#include "firmware_like/app/recorder.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

swba::app::ConfigTree g_tree;

int Usage() {
  std::fprintf(stderr,
               "usage: swba_record --config FILE.yaml --out DIR [--frames N] [--queue-slots K] [--png none|fast|small] [--quiet]\n"
               "  --config       the application config (board sim or linux; config/sim.yaml, config/board.yaml)\n"
               "  --out          the folder that gets mav0/ (overrides record.directory)\n"
               "  --frames       stop after N pairs (0 = until SIGINT/SIGTERM or the end of the data)\n"
               "  --queue-slots  pairs queued for the writer, K in [2, 1024] (record.queue_slots)\n"
               "  --png          PNG compression: none (stored), fast (default), small (record.png_compression)\n");
  return 2;
}

bool ParseInt(const char* text, long long lo, long long hi, long long* out) {
  char* end = nullptr;
  const long long v = std::strtoll(text, &end, 10);
  if (end == text || *end != '\0' || v < lo || v > hi) return false;
  *out = v;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace swba;
  const char* config_path = nullptr;
  const char* out_dir = nullptr;
  long long frames = -1, slots = -1;
  int png = -1;
  bool quiet = false;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* v = i + 1 < argc ? argv[i + 1] : nullptr;
    if (std::strcmp(a, "--config") == 0 && v != nullptr) config_path = argv[++i];
    else if (std::strcmp(a, "--out") == 0 && v != nullptr) out_dir = argv[++i];
    else if (std::strcmp(a, "--frames") == 0 && v != nullptr && ParseInt(v, 0, 1000000000LL, &frames)) ++i;
    else if (std::strcmp(a, "--queue-slots") == 0 && v != nullptr &&
             ParseInt(v, drivers::kMinRecordSlots, drivers::kMaxRecordSlots, &slots)) ++i;
    else if (std::strcmp(a, "--png") == 0 && v != nullptr && std::strcmp(v, "none") == 0) png = 0, ++i;
    else if (std::strcmp(a, "--png") == 0 && v != nullptr && std::strcmp(v, "fast") == 0) png = 1, ++i;
    else if (std::strcmp(a, "--png") == 0 && v != nullptr && std::strcmp(v, "small") == 0) png = 2, ++i;
    else if (std::strcmp(a, "--quiet") == 0) quiet = true;
    else return Usage();
  }
  if (config_path == nullptr) return Usage();
  app::AppConfig config;
  app::ConfigError error;
  if (!app::LoadConfig(config_path, &g_tree, &config, &error).ok()) {
    std::fprintf(stderr, "swba_record: config error: %s\n", error.text);
    return 2;
  }
  if (out_dir != nullptr) std::snprintf(config.record.directory, sizeof(config.record.directory), "%s", out_dir);
  if (config.record.directory[0] == '\0') {
    std::fprintf(stderr, "swba_record: no folder: give --out DIR (or record.directory)\n");
    return Usage();
  }
  if (slots > 0) config.record.queue_slots = static_cast<int>(slots);
  if (png >= 0) config.record.png_compression = png;

  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  {
    std::unique_ptr<app::ConfigTree> scratch(new (std::nothrow) app::ConfigTree);
    if (scratch == nullptr || !app::ResolveCalibration(&config, scratch.get(), &error).ok()) {
      std::fprintf(stderr, "swba_record: calibration: %s\n", error.text);
      return 2;
    }
  }
  app::Board* board = app::BoardFor(config.board);
  Status st = board != nullptr ? board->Init(config) : Status(StatusCode::kInvalidArgument, "unknown board");
  if (!st.ok()) {
    std::fprintf(stderr, "swba_record: %s: %s%s%s\n", app::BoardName(config.board), st.key() ? st.key() : "",
                 st.key() ? ": " : "", st.message());
    return 1;
  }
  static app::Recorder recorder;
  st = recorder.Start(config, board);
  if (!st.ok()) {
    std::fprintf(stderr, "swba_record: cannot record to %s: %s%s%s\n", config.record.directory, st.key() ? st.key() : "",
                 st.key() ? ": " : "", st.message());
    return 1;
  }
  if (!quiet) {
    std::printf("swba_record: %s -> %s (queue %d pairs, PNG %s)%s\n", board->description(),
                config.record.directory, config.record.queue_slots,
                drivers::PngCompressionName(static_cast<drivers::PngCompression>(config.record.png_compression)),
                frames > 0 ? "" : "; Ctrl-C stops");
  }
  std::fflush(stdout);
  app::RecordLoopOptions options;
  options.frames = frames > 0 ? static_cast<std::uint64_t>(frames) : 0;
  options.stop_flag = &g_stop;
  options.wait_timeout_ms = config.loop.wait_timeout_ms;
  options.max_consecutive_errors = config.loop.max_consecutive_errors;
  const app::RecordLoopResult r = app::RunRecordLoop(board, &recorder, options);
  if (r.end == app::RecordLoopEnd::kStartFailed) {
    std::fprintf(stderr, "swba_record: cannot start the devices: %s\n", r.start_status.message());
    (void)recorder.Stop();
    return 1;
  }
  (void)recorder.Stop();
  char line[1400];
  recorder.FormatEnd(line, sizeof(line));
  std::printf("%s\n", line);
  if (r.camera_errors > 0) {
    std::printf("camera: %llu errors, %llu restarts\n", static_cast<unsigned long long>(r.camera_errors),
                static_cast<unsigned long long>(r.camera_restarts));
  }
  const drivers::PairRecorderStats s = recorder.stats();
  std::printf("{\"pairs\": %llu, \"written\": %llu, \"dropped_oldest\": %llu, \"not_recorded\": %llu, "
              "\"out_of_order\": %llu, \"ended\": \"%s\", \"recording\": \"%s\", \"allocs_after_start\": %llu}\n",
              static_cast<unsigned long long>(r.pairs), static_cast<unsigned long long>(s.written),
              static_cast<unsigned long long>(s.dropped_oldest), static_cast<unsigned long long>(s.not_recorded),
              static_cast<unsigned long long>(s.out_of_order), app::RecordLoopEndName(r.end),
              drivers::RecordEndName(recorder.end()), static_cast<unsigned long long>(r.allocations));
  std::fflush(stdout);
  const drivers::RecordEnd e = recorder.end();
  return e == drivers::RecordEnd::kDiskFull || e == drivers::RecordEnd::kWriteError ? 3 : 0;
}
