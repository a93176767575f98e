// AppConfig: everything swba_fw reads from its one YAML file, validated at Init.
//
// Every field has a default; a file states only what differs. Every error names the key
// and the allowed range (ConfigError::text), and an unknown key is an error. Capacities
// are checked against the compile-time maxima of estimator/core/capacities.hpp. The
// sections and keys are listed in docs/configuration.md; config/*.yaml are examples.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "drivers/linux/v4l2_controls.hpp"
#include "estimator/camera/calibration.hpp"
#include "estimator/frontend/frontend.hpp"
#include "estimator/window/sliding_window.hpp"
#include "firmware_like/app/config_tree.hpp"
#include "firmware_like/app/mavlink_config.hpp"
#include "firmware_like/timing/worst_case.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::app {

enum class BoardKind : std::uint8_t { kSim, kReplay, kLinux };
const char* BoardName(BoardKind kind) noexcept;

// Where the stereo calibration comes from.
enum class CalibrationSource : std::uint8_t {
  kBoard,   // the board knows it: the simulated rig, or the dataset's own files (replay)
  kInline,  // swba's own format, in the `calibration` section of this file
  kKalibr,  // a Kalibr camchain.yaml (cam0 = left, cam1 = right)
  kEuroc,   // a pair of EuRoC/ASL sensor.yaml files
  kKitti,   // a KITTI calib.txt
  kOpenCv,         // an OpenCV cv::stereoCalibrate result (YAML from cv::FileStorage)
  kOpenCvFisheye,  // an OpenCV cv::fisheye::stereoCalibrate result (equidistant, 4 coefficients)
};

using Path = char[256];

struct CalibrationConfig {
  CalibrationSource source = CalibrationSource::kBoard;
  Path file = {};        // kalibr: camchain.yaml; kitti: calib.txt; euroc: cam0 sensor.yaml; opencv*: the YAML
  Path file_right = {};  // euroc: cam1 sensor.yaml
  StereoCalibration inline_calibration;  // kInline (also filled from Kalibr/EuRoC/KITTI/OpenCV at Init)
};

struct LoopConfig {
  std::uint64_t max_frames = 0;        // stop after this many processed frames (0: run until stopped)
  double budget_ms = 0.0;              // per-frame budget (0: the frame period) [ms]
  double solver_reserve_ms = 1.0;      // left unused by the solver for publishing [ms]
  double wait_timeout_ms = 200.0;      // WaitPair timeout [ms]
  double health_period_s = 1.0;        // health line every this many seconds of stream time (0: off)
  double progress_period_s = 5.0;      // progress line (frames, rate, drift) [s] (0: off)
  std::uint32_t reinit_after_degraded = 20;  // consecutive degraded frames before re-initialising
  bool drop_late_frames = true;        // drop a frame older than the budget instead of queueing
  bool charge_processing_time = true;  // virtual-time boards: advance their clock by the processing time
  bool realtime = false;               // sim, replay: pace frames at the stream's rate (wall_pacer.hpp)
  bool deterministic = false;          // no wall-clock deadline in the solver (iteration caps only), no
                                       // processing time charged to virtual clocks: output depends on input only
  bool mlockall = false;               // lock memory at Init (reported when not permitted)
  int realtime_priority = 0;           // SCHED_FIFO priority of the loop (0: leave as is)
  std::uint32_t max_consecutive_errors = 100;  // camera errors in a row before a reset of the device (Stop/Start)
};

// The global correction on the second core (correction_thread.hpp, docs/global_correction.md).
// The YAML section is `loop_closure:` (`loop:` is the real-time loop's).
struct LoopClosureConfig {
  bool enabled = false;                ///< run loop detection and the pose graph on a second thread
  std::uint32_t queue_capacity = 128;  ///< keyframes the loop may hand over before it drops the newest [2, 1024]
  std::uint32_t max_keyframes = 4096;  ///< pose-graph nodes (keyframes that left the window) [16, kMaxPoseGraphNodes]
  std::uint32_t min_loops = 5;         ///< accepted loops since the last correction before the next [1, 10000]
  double deadline_ms = 2000.0;         ///< wall-time bound of one pose-graph solve, real-time mode [ms] [1, 60000]
  std::uint32_t max_iterations = 20;   ///< LM iterations of one solve [1, 1000]
  std::uint32_t max_cg_iterations = 300;  ///< PCG iterations per LM step [1, 100000]
  double loop_loss_scale = 3.0;        ///< Cauchy kernel on loop edges [whitened units] [0.1, 100]
  std::uint32_t apply_delay_frames = 40;  ///< deterministic mode: a correction asked for at frame f is applied at f + this [1, 100]
  double wait_ms = 5000.0;             ///< deterministic mode: longest wait of the loop for the thread [ms] [0, 60000]
  int priority_below_loop = 10;        ///< SCHED_FIFO loop: the thread's priority this much lower [1, 98]
  int nice = 10;                       ///< loop not SCHED_FIFO: the thread's nice value [0, 19]
  int cpu = -1;                        ///< CPU the thread is pinned to (-1: the last online CPU when >= 2) [-1, 1023]
};

struct OutputConfig {
  Path directory = "out";              // trajectory.tum, frames.csv, report.json, report.svg
  bool trajectory_to_stdout = false;   // also print the TUM lines to stdout
  bool write_report = true;            // report.json/report.svg after the run (needs ground truth for errors)
  bool quiet = false;                  // no progress and health lines
  std::uint32_t record_capacity = 40000;  // frames kept for the report (allocated at Init)
};

// Recording the delivered pairs to an EuRoC folder (recorder.hpp; swba_fw --record, swba_record).
struct RecordConfig {
  Path directory = "";              // the folder that gets mav0/ (empty: no recording)
  int queue_slots = 16;             // pairs the loop may hand over before the oldest is dropped, 2..1024 [pairs]
  int png_compression = 1;          // drivers::PngCompression as int: 0 none, 1 fast, 2 small (lossless)
};

struct SimBoardConfig {
  int scenario = 0;                 // drivers::SimScenario as int (0: corridor loop)
  std::uint64_t world_seed = 1;
  int noise_amplitude = 0;          // [grey levels]
  std::uint64_t fault_seed = 42;
  double drop_left = 0.0, drop_right = 0.0, drop_both = 0.0;
  double missed_pulse = 0.0, duplicate_buffer = 0.0, black_frame = 0.0, saturated_frame = 0.0;
  double timestamp_jump = 0.0;
  std::int64_t timestamp_jitter_ns = 0;      // [ns]
  std::int64_t vanish_at_pulse = -1;
  std::int64_t vanish_pulses = 0;
  std::int64_t kidnap_at_frame = -1;
  double kidnap_jump_s = 0.0;       // [s] of scenario time
  bool external_trigger = true;
};

struct ReplayBoardConfig {
  bool kitti = false;
  Path root = {};
  Path ground_truth = {};
  double kitti_rate_hz = 10.0;      // [Hz]
  // Playback (drivers/replay/playback.hpp), set by swba_replay's options (no YAML key):
  std::uint32_t stride = 1;         // every stride-th recorded pair
  std::uint32_t start = 0;          // first recorded pair of the selection
  int order = 0;                    // drivers::PlaybackOrder as int (0 forward, 1 reverse, 2 palindrome)
  double gain = 1.0;                // brightness scale of both images, saturating at 255
  // Set by swba_replay --rosbag (no YAML key): root is then a frame spool
  // (drivers/replay/frame_spool.hpp) written from the bag, and `source` names the bag.
  bool spool = false;
  Path source = {};                 // what the spool was made from, for the report header
};

struct LinuxBoardConfig {
  Path left_device = "/dev/video0";
  Path right_device = "/dev/video1";
  Path trigger_chip = "/dev/gpiochip0";
  std::uint32_t trigger_line = 0;
  bool external_trigger = true;
  int v4l2_buffers = 4;
  std::uint32_t trigger_control_id = 0;
  int trigger_priority = 80;
  hal::PixelFormat pixel_format = hal::PixelFormat::kGrey8;  // what the cameras deliver (converted to 8-bit grey)
  int buffers_per_side = 6;                 // converted 8-bit frame slots per camera
  std::int32_t trigger_control_external = 1;      // trigger_control_id value for external trigger
  std::int32_t trigger_control_free_running = 0;  // trigger_control_id value for free-running
  double trigger_pulse_width_us = 1000.0;   // trigger high time [us]
  drivers::ControlSetting exposure;         // absent: as the device has it; "auto"; or a value (control units)
  drivers::ControlSetting gain;             // absent: as the device has it; "auto"; or a value (control units)
  Path left_control_device = "";            // exposure/gain on this node (a sensor subdev); empty: the video node
  Path right_control_device = "";
  double stamp_offset_us = 0.0;             // triggered: pair stamp = rising edge + this (delay + exposure / 2) [us]
  // Pair sync; < 0: derived from camera.fps (drivers/sync/pair_sync.hpp, ResolveSyncForRate).
  double sync_window_min_ms = -1.0;         // earliest frame stamp after its pulse [ms] (0.1 period)
  double sync_window_max_ms = -1.0;         // latest frame stamp after its pulse [ms] (0.9 period)
  double sync_grace_ms = -1.0;              // wait past a window for the other side's frame [ms] (0.8 period)
  double sync_tolerance_ms = -1.0;          // free-running: largest |t_left - t_right| [ms] (0.4 period)
};

// timing.*: the target this config is fitted to (config/targets/<board>.yaml, written by
// swba_timing --fit); when named, ParseConfig refuses a config whose worst-case frame under
// the model (firmware_like/timing/worst_case.hpp) does not fit BudgetMs().
struct TimingConfig {
  char target[64] = "";      // the board's name (empty: no check)
  double dram_share = 0.0;   // fraction of the DRAM bandwidth the other core uses, [0, 0.9]
  timing::UnitCosts cost_ns; // the target's cost per unit of each kernel [ns]
};

struct AppConfig {
  BoardKind board = BoardKind::kSim;
  int width = 752, height = 480;    // [px]
  double fps = 20.0;                // [Hz]
  CalibrationConfig calibration;
  WindowConfig window;
  frontend::FrontendConfig frontend;
  LoopConfig loop;
  OutputConfig output;
  RecordConfig record;
  SimBoardConfig sim;
  ReplayBoardConfig replay;
  LinuxBoardConfig linux_board;
  MavlinkConfig mavlink;
  TimingConfig timing;
  LoopClosureConfig loop_closure;

  double BudgetMs() const noexcept { return loop.budget_ms > 0.0 ? loop.budget_ms : 1000.0 / fps; }
};

// The full text of a config error: "<file>: <key> = <value>: <message> (allowed: <range>)".
struct ConfigError {
  char text[512] = {};
};

// Parses a loaded tree into `out` (defaults for absent keys). Nothing is half-applied: on
// error `out` is untouched. The returned Status's key may point into `tree` (an unknown
// key): keep the tree while the Status is used (ConfigError::text is a copy).
Status ParseConfig(const ConfigTree& tree, AppConfig* out, ConfigError* error) noexcept;
// Loads and parses `path`. `tree` is caller storage (large: ConfigTree::kMaxEntries entries).
Status LoadConfig(const char* path, ConfigTree* tree, AppConfig* out, ConfigError* error) noexcept;
// The worst-case frame's shape of a config (its capacities and work caps) for the model.
timing::WorkShape TimingShape(const AppConfig& config) noexcept;
// Reads a Kalibr camchain.yaml (cam0 = left, cam1 with T_cn_cnm1) into a calibration.
Status LoadKalibrCamchain(const char* path, ConfigTree* scratch, StereoCalibration* out,
                          ConfigError* error) noexcept;
// Resolves `config.calibration` for the sources that are files or inline (kBoard: no-op).
Status ResolveCalibration(AppConfig* config, ConfigTree* scratch, ConfigError* error) noexcept;

}  // namespace swba::app
