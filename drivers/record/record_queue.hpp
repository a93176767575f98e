// RecordQueue: the bounded hand-over from the real-time loop to the recorder's writer thread.
//
// `slots` pairs of image buffers, allocated at Allocate and never resized. The producer (the
// loop) copies a delivered pair into a slot and returns; the consumer (the writer thread)
// takes the oldest queued slot, writes it and gives it back. Each slot is in one state:
//
//   kFree --Offer--> kFilling --copy done--> kQueued --Take--> kWriting --Done--> kFree
//                       ^                       |
//                       +--- Offer, no slot free: the oldest queued pair is overwritten
//
// When every slot is queued or being written the OLDEST queued pair is dropped and counted
// (dropped_oldest): the newest pairs are kept, as on a live stream the latest data matters
// most, and the producer never waits. Offer never blocks, allocates or makes a system call
// other than the consumer's wake-up (sem_post, which does not block). Each slot's state
// and offer sequence share one 64-bit atomic (sequence * 4 + state): the only contended
// transition is a queued slot, which both the consumer (Take, oldest first) and the
// producer (drop-oldest) may claim, and a compare-exchange on the exact (sequence, kQueued)
// value decides who wins, so a slot re-queued in between is never mistaken for the old one.
#pragma once

#include <semaphore.h>

#include <atomic>
#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

inline constexpr int kMinRecordSlots = 2;
inline constexpr int kMaxRecordSlots = 1024;

// A pose the producer attaches to a pair (ground truth of a simulated rig).
struct RecordPose {
  bool valid = false;
  double position_m[3] = {0, 0, 0};              // [m], left camera in the world
  double orientation_xyzw[4] = {0, 0, 0, 1};     // unit quaternion, Hamilton, x y z w
};

// One queued pair: the images as delivered, and everything of the StereoFrame but views.
struct RecordedPair {
  MutableImageView left, right;  // slot-owned, stride = width
  hal::ImageMeta left_meta, right_meta;
  bool triggered = false;
  std::uint64_t trigger_sequence = 0;
  std::int64_t trigger_time_ns = 0;  // [ns]
  std::uint64_t pair_index = 0;
  RecordPose pose;
  std::uint64_t sequence = 0;        // offer order (the queue's own), 0-based
};

struct RecordQueueCounters {
  std::uint64_t offered = 0;         // pairs Offer was given
  std::uint64_t dropped_oldest = 0;  // queued pairs overwritten because no slot was free
  std::uint64_t refused = 0;         // not copied: wrong image size, or no slot could be claimed
};

class RecordQueue {
 public:
  RecordQueue() noexcept;
  ~RecordQueue();
  RecordQueue(const RecordQueue&) = delete;
  RecordQueue& operator=(const RecordQueue&) = delete;

  // Allocates `slots` pairs of width x height images (init only).
  Status Allocate(int slots, int width, int height) noexcept;

  // Producer. Copies the pair (and `pose` when given) into a slot; false when refused.
  bool Offer(const hal::StereoFrame& frame, const RecordPose* pose) noexcept;
  // Slots neither queued nor being written (the producer may wait on this where it has no
  // real-time duty, e.g. a recorder on a simulated board).
  int free_slots() const noexcept;

  // Consumer. The oldest queued pair, waiting up to timeout_ns [ns] (0: do not wait; the
  // wait ends early at Offer and at Wake); null when none. Give it back with Done.
  RecordedPair* Take(std::int64_t timeout_ns) noexcept;
  void Done(RecordedPair* pair) noexcept;
  // Ends a consumer's wait in Take (at shutdown).
  void Wake() noexcept;

  // Any thread: a consistent-enough snapshot (each counter read atomically).
  RecordQueueCounters counters() const noexcept;
  int slots() const noexcept { return slot_count_; }

 private:
  enum State : std::uint64_t { kFree = 0, kFilling = 1, kQueued = 2, kWriting = 3 };
  static constexpr std::uint64_t kStateMask = 3;
  // The queued slot with the lowest sequence (its state word in *word), or -1.
  int OldestQueued(std::uint64_t* word) const noexcept;

  InitBuffer<std::uint8_t> pixels_;
  InitBuffer<RecordedPair> pairs_;
  InitBuffer<std::atomic<std::uint64_t>> state_;
  int slot_count_ = 0;
  int width_ = 0, height_ = 0;
  std::uint64_t next_sequence_ = 0;  // producer only
  std::atomic<std::uint64_t> offered_{0}, dropped_oldest_{0}, refused_{0};
  sem_t wake_;
  bool sem_ok_ = false;
};

}  // namespace swba::drivers
