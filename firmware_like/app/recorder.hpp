// Recorder: the application's side of recording (drivers/record/pair_recorder.hpp): the
// board's calibration as the two sensor.yaml, the board's ground truth (sim) beside each
// pair, and the counters for the health line and the report.
//
// Lifecycle around App (run.cpp): App::Init -> Recorder::Start (allocates, starts the
// writer thread) -> App::SetRecorder -> Arm -> Run (ProcessPair offers every delivered
// pair, before the late-frame check: the recording holds what the cameras delivered) ->
// Shutdown (the drained pairs are offered too) -> Recorder::Stop (drains the queue).
// swba_record drives a board the same way without the estimator.
//
// sensor.yaml: cam0's T_BS is the calibration's T_body_left; cam1's is
// T_body_left * T_right_left^-1, so the stereo extrinsic read back is the one in use. Both
// cameras get their own intrinsics and radial-tangential coefficients.
#pragma once

#include <csignal>
#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "drivers/record/pair_recorder.hpp"
#include "firmware_like/app/board.hpp"
#include "firmware_like/app/config.hpp"

namespace swba::app {

class Recorder {
 public:
  // Opens config.record.directory for `board` (Init done: its calibration and image size
  // are known). `storage`: the write layer (null: POSIX files; tests inject faults).
  Status Start(const AppConfig& config, Board* board, drivers::RecordStorage* storage = nullptr) noexcept;
  // Real-time side: copies the pair, with the board's ground truth when it has it.
  void Offer(const hal::StereoFrame& frame) noexcept;
  // Drains and closes. The failure that ended the recording, if any.
  Status Stop() noexcept { return recorder_.Stop(); }

  bool started() const noexcept { return board_ != nullptr; }
  int free_slots() const noexcept { return recorder_.free_slots(); }
  drivers::PairRecorderStats stats() const noexcept { return recorder_.stats(); }
  drivers::RecordEnd end() const noexcept { return recorder_.end(); }
  // The health line's fields: rec_written, rec_dropped (queue full), rec_not_recorded,
  // rec_state (recording, stopped, disk_full, write_error).
  void FormatHealth(char* out, std::size_t n) const noexcept;
  void FormatEnd(char* out, std::size_t n) const noexcept { recorder_.FormatEnd(out, n); }

 private:
  drivers::PairRecorder recorder_;
  Board* board_ = nullptr;
};

// swba_record's loop: the board's pairs to the recorder, without estimating.
struct RecordLoopOptions {
  std::uint64_t frames = 0;                              // pairs to take (0: until stopped or the data ends)
  const volatile std::sig_atomic_t* stop_flag = nullptr;  // SIGINT/SIGTERM
  // A board with a virtual clock (sim, replay) has no real time to keep: the loop waits
  // for a free slot instead of letting the queue drop (every pair is recorded). False: the
  // drop-oldest policy applies as on a live rig.
  bool wait_on_virtual_time = true;
  double wait_timeout_ms = 200.0;                        // WaitPair timeout [ms]
  std::uint32_t max_consecutive_errors = 100;            // camera errors in a row before Stop/Start
  // Called with each delivered pair before it is offered (tests: checksums). May be null.
  void (*pair_hook)(void* ctx, const hal::StereoFrame& frame) = nullptr;
  void* pair_hook_ctx = nullptr;
};

enum class RecordLoopEnd : std::uint8_t { kFrames, kEndOfData, kStopRequested, kStartFailed };
const char* RecordLoopEndName(RecordLoopEnd end) noexcept;

struct RecordLoopResult {
  RecordLoopEnd end = RecordLoopEnd::kFrames;
  std::uint64_t pairs = 0;                // delivered and offered (the drain included)
  std::uint64_t camera_errors = 0;        // WaitPair errors and timeouts
  std::uint64_t camera_restarts = 0;
  std::uint64_t allocations = 0;          // heap allocations of the process between Start and Stop
  Status start_status;                    // the board's Start, when it failed
};

// Start the board, forbid the heap, move pairs until the end, stop the trigger, drain,
// stop the board, allow the heap. The recorder is not stopped (call Recorder::Stop).
RecordLoopResult RunRecordLoop(Board* board, Recorder* recorder, const RecordLoopOptions& options) noexcept;

// The calibration as EuRoC sensor.yaml values (cam0 = left, cam1 = right).
void EurocCamerasOf(const StereoCalibration& calibration, double rate_hz, drivers::EurocCameraInfo out[2]) noexcept;

}  // namespace swba::app
