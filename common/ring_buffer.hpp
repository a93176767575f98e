// Fixed-capacity FIFOs; neither ever allocates nor blocks.
//
// RingBuffer<T, N>  single-threaded. Full-queue policy chosen per call:
//                   TryPush refuses the new element, PushOverwrite drops the oldest.
// SpscRing<T, N>    one producer thread, one consumer thread, lock-free. The producer
//                   never blocks: when full TryPush refuses and the producer counts an
//                   overrun (a trigger thread must not wait for the main loop).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "common/assert.hpp"

namespace swba {

template <typename T, std::size_t N>
class RingBuffer {
  static_assert(N > 0, "RingBuffer needs a capacity");
  static_assert(std::is_trivially_copyable_v<T>, "RingBuffer holds plain values");

 public:
  static constexpr std::size_t kCapacity = N;

  std::size_t size() const noexcept { return size_; }
  static constexpr std::size_t capacity() noexcept { return N; }
  bool empty() const noexcept { return size_ == 0; }
  bool full() const noexcept { return size_ == N; }

  // Policy "refuse newest": returns false and leaves the queue unchanged when full.
  [[nodiscard]] bool TryPush(const T& v) noexcept {
    if (full()) return false;
    items_[(head_ + size_) % N] = v;
    ++size_;
    return true;
  }
  // Policy "drop oldest": always stores v; returns true when an old element was dropped
  // (its value is written to *dropped if given).
  bool PushOverwrite(const T& v, T* dropped = nullptr) noexcept {
    bool was_full = full();
    if (was_full) {
      if (dropped) *dropped = items_[head_];
      head_ = (head_ + 1) % N;
      --size_;
    }
    items_[(head_ + size_) % N] = v;
    ++size_;
    return was_full;
  }
  [[nodiscard]] bool TryPop(T* out) noexcept {
    if (empty()) return false;
    *out = items_[head_];
    head_ = (head_ + 1) % N;
    --size_;
    return true;
  }
  // i = 0 is the oldest.
  const T& operator[](std::size_t i) const noexcept {
    SWBA_ASSERT_MSG(i < size_, "RingBuffer index out of range");
    return items_[(head_ + i) % N];
  }
  T& operator[](std::size_t i) noexcept {
    SWBA_ASSERT_MSG(i < size_, "RingBuffer index out of range");
    return items_[(head_ + i) % N];
  }
  const T& front() const noexcept { return (*this)[0]; }
  const T& back() const noexcept { return (*this)[size_ - 1]; }
  void PopFront() noexcept {
    SWBA_ASSERT_MSG(size_ > 0, "PopFront on an empty RingBuffer");
    head_ = (head_ + 1) % N;
    --size_;
  }
  // Removes element i (0 = oldest), keeping the order of the rest.
  void Erase(std::size_t i) noexcept {
    SWBA_ASSERT_MSG(i < size_, "RingBuffer erase out of range");
    for (std::size_t k = i; k + 1 < size_; ++k) (*this)[k] = (*this)[k + 1];
    --size_;
  }
  void Clear() noexcept { head_ = size_ = 0; }

 private:
  T items_[N] = {};
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

// Lamport's single-producer single-consumer ring with acquire/release indices.
// N must be a power of two; indices run freely and wrap modulo 2^64.
template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "SpscRing capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "SpscRing holds plain values");

 public:
  static constexpr std::size_t kCapacity = N;

  // Producer side. Returns false when full (nothing is overwritten, nothing waits).
  [[nodiscard]] bool TryPush(const T& v) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail >= N) return false;
    items_[head & (N - 1)] = v;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  // Consumer side.
  [[nodiscard]] bool TryPop(T* out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    if (tail == head) return false;
    *out = items_[tail & (N - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  // Either side; a snapshot that may be stale by the time it is read.
  std::size_t SizeApprox() const noexcept {
    return static_cast<std::size_t>(head_.load(std::memory_order_acquire) -
                                    tail_.load(std::memory_order_acquire));
  }

 private:
  // Producer and consumer indices on separate cache lines to avoid false sharing.
  alignas(64) std::atomic<std::uint64_t> head_{0};
  alignas(64) std::atomic<std::uint64_t> tail_{0};
  alignas(64) T items_[N] = {};
};

}  // namespace swba
