// PairRecorder: stereo pairs recorded to an EuRoC folder off the real-time thread.
//
//   loop thread (real time)                 writer thread (SCHED_OTHER, nice)
//   Offer: copy into a free slot  --queue-->  Take oldest -> PNG encode x2 -> EurocWriter
//          (no slot: drop the oldest queued)              -> Done (slot free again)
//
// Everything is allocated at Start: the queue's image slots, the encoder's arena and
// output buffer, the writer's paths; the thread is created there too. Afterwards neither
// thread touches the heap. Offer never blocks, allocates or does I/O (RecordQueue). The
// writer thread is created with an explicit SCHED_OTHER policy (a loop running SCHED_FIFO
// does not hand its priority to the disk writes, and preempts them) at nice 10 (a loop
// without real-time rights still comes first).
//
// The recording ends at Stop (the queue is drained first: every pair offered before Stop
// is written or counted), or at the first write failure (disk full, an I/O error): then
// the folder holds every pair up to the last complete one (EurocWriter's order), later
// offers are counted as not recorded, and the loop goes on estimating.
#pragma once

#include <pthread.h>

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "drivers/record/euroc_writer.hpp"
#include "drivers/record/png_encoder.hpp"
#include "drivers/record/record_queue.hpp"
#include "drivers/record/record_storage.hpp"

namespace swba::drivers {

struct PairRecorderConfig {
  const char* directory = nullptr;  // the folder holding mav0/ (created)
  int queue_slots = 16;             // [pairs] in [kMinRecordSlots, kMaxRecordSlots]
  PngCompression png = PngCompression::kFast;
  int width = 0, height = 0;        // [px] of both images
  EurocCameraInfo cameras[2];       // cam0 = left, cam1 = right
  bool with_ground_truth = false;   // write mav0/state_groundtruth_estimate0 (pairs with a pose)
};

enum class RecordEnd : std::uint8_t {
  kNotStarted,
  kRecording,
  kStopped,     // Stop was called: every offered pair written or counted
  kDiskFull,    // ENOSPC, EDQUOT, EFBIG
  kWriteError,  // another write, fsync or close failure
};
const char* RecordEndName(RecordEnd end) noexcept;

struct PairRecorderStats {
  std::uint64_t offered = 0;         // pairs given to Offer
  std::uint64_t written = 0;         // complete pairs in the folder
  std::uint64_t dropped_oldest = 0;  // queue full: the oldest queued pair overwritten
  std::uint64_t refused = 0;         // wrong image size (or no slot could be claimed)
  std::uint64_t out_of_order = 0;    // a stamp not after the previous pair's: not written
  std::uint64_t not_recorded = 0;    // offered or still queued after the writer stopped on a failure
  std::uint64_t png_bytes = 0;       // [bytes]
};

class PairRecorder {
 public:
  PairRecorder() noexcept = default;
  ~PairRecorder();
  PairRecorder(const PairRecorder&) = delete;
  PairRecorder& operator=(const PairRecorder&) = delete;

  // Allocates, opens the folder (sensor.yaml, csv headers) and starts the writer thread.
  // `storage`: the write layer (null: POSIX files). Not owned.
  Status Start(const PairRecorderConfig& config, RecordStorage* storage = nullptr) noexcept;
  // Real-time side: copies the pair (and its pose) into a slot. False when not recorded.
  bool Offer(const hal::StereoFrame& frame, const RecordPose* pose) noexcept;
  // Slots free for Offer without dropping (a producer without real-time duty may wait).
  int free_slots() const noexcept { return queue_.free_slots(); }
  // Drains the queue, ends the writer thread, closes the files. Returns the failure that
  // ended the recording, if one did. Safe to call twice.
  Status Stop() noexcept;

  RecordEnd end() const noexcept { return end_.load(std::memory_order_acquire); }
  PairRecorderStats stats() const noexcept;
  // One line: where, how it ended (and why), the counts written/dropped.
  void FormatEnd(char* out, std::size_t n) const noexcept;
  const char* directory() const noexcept { return writer_.root(); }

 private:
  static void* ThreadMain(void* self) noexcept;
  void Run() noexcept;

  PairRecorderConfig config_;
  PosixStorage posix_;
  RecordStorage* storage_ = nullptr;
  RecordQueue queue_;
  PngEncoder encoder_;
  EurocWriter writer_;
  pthread_t thread_{};
  bool thread_started_ = false;
  std::atomic<bool> thread_running_{false};  // set by the writer thread first thing (Start waits)
  std::atomic<bool> stop_{false};
  std::atomic<RecordEnd> end_{RecordEnd::kNotStarted};
  std::atomic<std::uint64_t> written_{0}, out_of_order_{0}, not_recorded_{0}, png_bytes_{0};
  Status failure_;         // written by the writer thread before end_ leaves kRecording
  int failure_errno_ = 0;
  char failure_path_[EurocWriter::kMaxPath] = {};
};

}  // namespace swba::drivers
