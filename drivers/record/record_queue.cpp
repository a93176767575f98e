#include "drivers/record/record_queue.hpp"

#include <errno.h>
#include <time.h>

#include <cstring>

namespace swba::drivers {
namespace {

void CopyImage(const ImageView& from, const MutableImageView& to) noexcept {
  for (int y = 0; y < to.height; ++y) std::memcpy(to.Row(y), from.Row(y), static_cast<std::size_t>(to.width));
}

}  // namespace

RecordQueue::RecordQueue() noexcept { sem_ok_ = sem_init(&wake_, 0, 0) == 0; }

RecordQueue::~RecordQueue() {
  if (sem_ok_) sem_destroy(&wake_);
}

Status RecordQueue::Allocate(int slots, int width, int height) noexcept {
  if (!sem_ok_) return Status(StatusCode::kIoError, "cannot create the recorder's semaphore");
  if (slots < kMinRecordSlots || slots > kMaxRecordSlots) {
    return Status(StatusCode::kInvalidArgument, "must be in [2, 1024] pairs", "queue_slots", slots);
  }
  if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
    return Status(StatusCode::kInvalidArgument, "image size must be in [1, 8192] px", "width");
  }
  const std::size_t image = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  SWBA_RETURN_IF_ERROR(pixels_.Allocate(2 * image * static_cast<std::size_t>(slots)));
  SWBA_RETURN_IF_ERROR(pairs_.Allocate(static_cast<std::size_t>(slots)));
  SWBA_RETURN_IF_ERROR(state_.Allocate(static_cast<std::size_t>(slots)));
  for (int i = 0; i < slots; ++i) {
    RecordedPair& p = pairs_[static_cast<std::size_t>(i)];
    std::uint8_t* base = pixels_.data() + 2 * image * static_cast<std::size_t>(i);
    p.left = MutableImageView{base, width, height, width};
    p.right = MutableImageView{base + image, width, height, width};
    state_[static_cast<std::size_t>(i)].store(kFree, std::memory_order_relaxed);
  }
  slot_count_ = slots;
  width_ = width;
  height_ = height;
  next_sequence_ = 0;
  return Status::Ok();
}

int RecordQueue::OldestQueued(std::uint64_t* word) const noexcept {
  int best = -1;
  std::uint64_t best_word = 0;
  for (int i = 0; i < slot_count_; ++i) {
    const std::uint64_t w = state_[static_cast<std::size_t>(i)].load(std::memory_order_acquire);
    if ((w & kStateMask) != kQueued) continue;
    if (best < 0 || w < best_word) {  // same state bits: the word orders by sequence
      best = i;
      best_word = w;
    }
  }
  *word = best_word;
  return best;
}

bool RecordQueue::Offer(const hal::StereoFrame& frame, const RecordPose* pose) noexcept {
  offered_.fetch_add(1, std::memory_order_relaxed);
  if (slot_count_ == 0 || frame.left.width != width_ || frame.left.height != height_ ||
      frame.right.width != width_ || frame.right.height != height_ || frame.left.empty() || frame.right.empty()) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // A free slot: only this thread leaves kFree, so a plain store claims it.
  int slot = -1;
  for (int i = 0; i < slot_count_ && slot < 0; ++i) {
    std::atomic<std::uint64_t>& s = state_[static_cast<std::size_t>(i)];
    if ((s.load(std::memory_order_acquire) & kStateMask) == kFree) {
      s.store(kFilling, std::memory_order_relaxed);
      slot = i;
    }
  }
  // None: overwrite the oldest queued pair, unless the writer takes it first. Each lost
  // race means the writer claimed a slot (it holds one at a time), so two rounds suffice;
  // the bound only guards the loop.
  for (int attempt = 0; slot < 0 && attempt < slot_count_ + 2; ++attempt) {
    std::uint64_t word = 0;
    const int oldest = OldestQueued(&word);
    if (oldest < 0) {
      // Everything is being written or filled: a slot may have come free meanwhile.
      for (int i = 0; i < slot_count_ && slot < 0; ++i) {
        std::atomic<std::uint64_t>& s = state_[static_cast<std::size_t>(i)];
        if ((s.load(std::memory_order_acquire) & kStateMask) == kFree) {
          s.store(kFilling, std::memory_order_relaxed);
          slot = i;
        }
      }
      continue;
    }
    std::uint64_t expected = word;
    if (state_[static_cast<std::size_t>(oldest)].compare_exchange_strong(expected, kFilling, std::memory_order_acq_rel,
                                                                          std::memory_order_acquire)) {
      dropped_oldest_.fetch_add(1, std::memory_order_relaxed);
      slot = oldest;
    }
  }
  if (slot < 0) {
    refused_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  RecordedPair& p = pairs_[static_cast<std::size_t>(slot)];
  CopyImage(frame.left, p.left);
  CopyImage(frame.right, p.right);
  p.left_meta = frame.left_meta;
  p.right_meta = frame.right_meta;
  p.triggered = frame.triggered;
  p.trigger_sequence = frame.trigger_sequence;
  p.trigger_time_ns = frame.trigger_time_ns;
  p.pair_index = frame.pair_index;
  p.pose = pose != nullptr ? *pose : RecordPose{};
  p.sequence = next_sequence_++;
  state_[static_cast<std::size_t>(slot)].store(p.sequence * 4 + kQueued, std::memory_order_release);
  (void)sem_post(&wake_);
  return true;
}

int RecordQueue::free_slots() const noexcept {
  int n = 0;
  for (int i = 0; i < slot_count_; ++i) {
    n += (state_[static_cast<std::size_t>(i)].load(std::memory_order_acquire) & kStateMask) == kFree ? 1 : 0;
  }
  return n;
}

RecordedPair* RecordQueue::Take(std::int64_t timeout_ns) noexcept {
  bool waited = false;
  for (;;) {
    std::uint64_t word = 0;
    const int oldest = OldestQueued(&word);
    if (oldest >= 0) {
      // One scan is not a snapshot: a slot read before its pair was queued hides that pair
      // from it, while a younger one queued after it is found in a slot read later. A second
      // scan sees every pair queued before the first one found its oldest, so the two agree
      // only when nothing older is queued.
      std::uint64_t again = 0;
      if (OldestQueued(&again) != oldest || again != word) continue;
      std::uint64_t expected = word;
      if (state_[static_cast<std::size_t>(oldest)].compare_exchange_strong(
              expected, (word & ~kStateMask) | kWriting, std::memory_order_acq_rel, std::memory_order_acquire)) {
        return &pairs_[static_cast<std::size_t>(oldest)];
      }
      continue;  // the producer overwrote it: look again
    }
    if (waited || timeout_ns <= 0) return nullptr;
    timespec deadline{};
    clock_gettime(CLOCK_REALTIME, &deadline);
    const std::int64_t ns = deadline.tv_nsec + timeout_ns % 1000000000LL;
    deadline.tv_sec += static_cast<time_t>(timeout_ns / 1000000000LL + ns / 1000000000LL);
    deadline.tv_nsec = static_cast<long>(ns % 1000000000LL);
    while (sem_timedwait(&wake_, &deadline) != 0 && errno == EINTR) {
    }
    waited = true;
  }
}

void RecordQueue::Done(RecordedPair* pair) noexcept {
  if (pair == nullptr) return;
  const std::ptrdiff_t i = pair - pairs_.data();
  if (i < 0 || i >= slot_count_) return;
  state_[static_cast<std::size_t>(i)].store(kFree, std::memory_order_release);
}

void RecordQueue::Wake() noexcept { (void)sem_post(&wake_); }

RecordQueueCounters RecordQueue::counters() const noexcept {
  RecordQueueCounters c;
  c.offered = offered_.load(std::memory_order_relaxed);
  c.dropped_oldest = dropped_oldest_.load(std::memory_order_relaxed);
  c.refused = refused_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace swba::drivers
