// Arena: the estimator's memory, taken once.
//
// On the board the arena wraps a static buffer sized from the compile-time capacities;
// offline tools wrap one buffer sized from the problem. Every solver/window buffer is
// carved out of it at Init; nothing is ever returned or carved afterwards. Running out is
// a Status at Init, never later.
#pragma once

#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

#include "common/status.hpp"

namespace swba {

class Arena {
 public:
  Arena() noexcept = default;
  Arena(void* buffer, std::size_t bytes) noexcept
      : base_(static_cast<std::uint8_t*>(buffer)), capacity_(bytes) {}

  // Value-initialised array of n T, or null when the arena is exhausted (then
  // `exhausted()` stays true so one check after all carving suffices).
  template <typename T>
  T* Allocate(std::size_t n) noexcept {
    static_assert(std::is_trivially_destructible_v<T>, "arena memory is never destroyed");
    constexpr std::size_t kAlign = alignof(T) > 16 ? alignof(T) : 16;
    // Align the absolute address (the buffer itself may be less aligned than T).
    const std::uintptr_t base = reinterpret_cast<std::uintptr_t>(base_);
    const std::size_t offset =
        static_cast<std::size_t>(((base + used_ + kAlign - 1) & ~(std::uintptr_t{kAlign} - 1)) - base);
    // Sizes saturate at SIZE_MAX instead of wrapping (a 32-bit size_t wraps at 4 GiB): a
    // request no size_t holds exhausts the arena and BytesNeeded() reads SIZE_MAX.
    constexpr std::size_t kMax = static_cast<std::size_t>(-1);
    const std::size_t bytes = n > kMax / sizeof(T) ? kMax : n * sizeof(T);
    if (base_ == nullptr || offset > capacity_ || bytes > capacity_ - offset) {
      exhausted_ = true;
      // Sizing (no buffer) cannot know the final alignment: count the worst-case padding.
      const std::size_t pad = used_ > kMax - (kAlign - 1) ? kMax : used_ + (kAlign - 1);
      const std::size_t worst = bytes > kMax - pad ? kMax : pad + bytes;
      needed_ = worst > needed_ ? worst : needed_;
      used_ = worst;
      return nullptr;
    }
    T* p = reinterpret_cast<T*>(base_ + offset);
    for (std::size_t i = 0; i < n; ++i) new (p + i) T();
    used_ = offset + bytes;
    return p;
  }

  std::size_t used() const noexcept { return used_; }
  std::size_t capacity() const noexcept { return capacity_; }
  bool exhausted() const noexcept { return exhausted_; }
  // After a failed carve: how many bytes the arena would have needed in all.
  std::size_t BytesNeeded() const noexcept { return used_ > needed_ ? used_ : needed_; }

  Status Check(const char* what) const noexcept {
    return exhausted_ ? Status(StatusCode::kCapacityExceeded, "arena too small", what)
                      : Status::Ok();
  }

 private:
  std::uint8_t* base_ = nullptr;
  std::size_t capacity_ = 0;
  std::size_t used_ = 0;
  std::size_t needed_ = 0;
  bool exhausted_ = false;
};

// Counts the bytes a sequence of Allocate calls needs, without memory: run the same
// Init code against a SizingArena (an Arena with no buffer) and read BytesNeeded().
inline Arena SizingArena() noexcept { return Arena(nullptr, 0); }

}  // namespace swba
