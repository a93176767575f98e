// Pool<T, N>: fixed slots handed out by generational handles.
//
// A handle is (slot index, generation). Releasing a slot bumps its generation, so
// every handle to the old occupant becomes stale: Get() returns null for it and
// Release() refuses it. A stale landmark handle is detected, never dereferenced.
// Policy when full: Allocate returns an invalid handle; the owner evicts by its
// documented score and counts it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <utility>

#include "common/assert.hpp"

namespace swba {

template <typename T>
struct PoolHandle {
  std::uint32_t index = 0;
  std::uint32_t generation = 0;  // 0 never names a live slot
  bool valid() const noexcept { return generation != 0; }
  friend bool operator==(PoolHandle a, PoolHandle b) noexcept {
    return a.index == b.index && a.generation == b.generation;
  }
  friend bool operator!=(PoolHandle a, PoolHandle b) noexcept { return !(a == b); }
};

template <typename T, std::size_t N>
class Pool {
  static_assert(N > 0 && N < 0xffffffffu, "Pool capacity out of range");

 public:
  using Handle = PoolHandle<T>;
  static constexpr std::size_t kCapacity = N;

  Pool() noexcept {
    for (std::size_t i = 0; i < N; ++i) {
      free_[i] = static_cast<std::uint32_t>(N - 1 - i);  // hand out slot 0 first
      generation_[i] = 1;
      live_[i] = false;
    }
    free_count_ = N;
  }
  ~Pool() { Clear(); }
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  std::size_t size() const noexcept { return N - free_count_; }
  static constexpr std::size_t capacity() noexcept { return N; }
  bool full() const noexcept { return free_count_ == 0; }

  // Constructs a T in a free slot. Returns an invalid handle when full.
  template <typename... Args>
  [[nodiscard]] Handle Allocate(Args&&... args) noexcept {
    if (free_count_ == 0) return Handle{};
    const std::uint32_t i = free_[--free_count_];
    new (Slot(i)) T(std::forward<Args>(args)...);
    live_[i] = true;
    return Handle{i, generation_[i]};
  }
  // Null for invalid or stale handles.
  T* Get(Handle h) noexcept {
    return IsLive(h) ? Slot(h.index) : nullptr;
  }
  const T* Get(Handle h) const noexcept {
    return IsLive(h) ? Slot(h.index) : nullptr;
  }
  bool IsLive(Handle h) const noexcept {
    return h.valid() && h.index < N && live_[h.index] && generation_[h.index] == h.generation;
  }
  // Returns false (and changes nothing) for an invalid or stale handle.
  [[nodiscard]] bool Release(Handle h) noexcept {
    if (!IsLive(h)) return false;
    ReleaseSlot(h.index);
    return true;
  }
  void Clear() noexcept {
    for (std::uint32_t i = 0; i < N; ++i) {
      if (live_[i]) ReleaseSlot(i);
    }
  }
  // Calls f(handle, T&) for every live element in slot order (deterministic).
  template <typename F>
  void ForEach(F&& f) noexcept {
    for (std::uint32_t i = 0; i < N; ++i) {
      if (live_[i]) f(Handle{i, generation_[i]}, *Slot(i));
    }
  }
  // Handle of the live element in slot i, or an invalid handle.
  Handle HandleAt(std::size_t i) const noexcept {
    if (i >= N || !live_[i]) return Handle{};
    return Handle{static_cast<std::uint32_t>(i), generation_[i]};
  }

 private:
  T* Slot(std::uint32_t i) noexcept {
    return std::launder(reinterpret_cast<T*>(storage_ + i * sizeof(T)));
  }
  const T* Slot(std::uint32_t i) const noexcept {
    return std::launder(reinterpret_cast<const T*>(storage_ + i * sizeof(T)));
  }
  void ReleaseSlot(std::uint32_t i) noexcept {
    Slot(i)->~T();
    live_[i] = false;
    // Skip 0 on wrap-around: generation 0 marks the invalid handle.
    generation_[i] = generation_[i] + 1u == 0u ? 1u : generation_[i] + 1u;
    free_[free_count_++] = i;
  }

  alignas(T) unsigned char storage_[N * sizeof(T)];
  std::uint32_t generation_[N];
  std::uint32_t free_[N];
  bool live_[N];
  std::size_t free_count_ = 0;
};

}  // namespace swba
