// FramePool: the driver-owned 8-bit image buffers of both sides, with ownership states.
//
// A slot is Free, Filling (driver writes it), Queued (inside the pair sync) or Held (the
// application has it through a StereoFrame). Handles carry a generation per slot, so a
// stale or double Release is refused and counted instead of freeing someone else's image.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

class FramePool {
 public:
  static constexpr int kMaxSlotsPerSide = 15;  // slot index fits 4 bits of the handle

  enum class State : std::uint8_t { kFree, kFilling, kQueued, kHeld };

  Status Allocate(int slots_per_side, int width, int height) noexcept {
    if (slots_per_side < 2 || slots_per_side > kMaxSlotsPerSide) {
      return Status(StatusCode::kInvalidArgument, "buffers per side must be in [2, 15]",
                    "buffers_per_side", slots_per_side);
    }
    if (width <= 0 || height <= 0 || width > 8192 || height > 8192) {
      return Status(StatusCode::kInvalidArgument, "image size out of range", "width");
    }
    slots_ = slots_per_side;
    width_ = width;
    height_ = height;
    const std::size_t bytes = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
    SWBA_RETURN_IF_ERROR(storage_.Allocate(bytes * static_cast<std::size_t>(2 * slots_)));
    for (int s = 0; s < 2; ++s) {
      for (int i = 0; i < kMaxSlotsPerSide; ++i) {
        state_[s][i] = State::kFree;
        generation_[s][i] = 1;
      }
    }
    return Status::Ok();
  }

  int slots() const noexcept { return slots_; }
  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }

  // A free slot of side (0 left, 1 right) now Filling, or -1 when every slot is taken.
  int Acquire(int side) noexcept {
    for (int i = 0; i < slots_; ++i) {
      if (state_[side][i] == State::kFree) {
        state_[side][i] = State::kFilling;
        return i;
      }
    }
    return -1;
  }
  void SetState(int side, int slot, State state) noexcept { state_[side][slot] = state; }
  State GetState(int side, int slot) const noexcept { return state_[side][slot]; }
  void Free(int side, int slot) noexcept {
    if (slot >= 0 && slot < slots_) state_[side][slot] = State::kFree;
  }
  int FreeCount(int side) const noexcept {
    int n = 0;
    for (int i = 0; i < slots_; ++i) n += state_[side][i] == State::kFree ? 1 : 0;
    return n;
  }

  MutableImageView Image(int side, int slot) noexcept {
    const std::size_t bytes = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
    std::uint8_t* p = storage_.data() + bytes * static_cast<std::size_t>(side * slots_ + slot);
    return MutableImageView{p, width_, height_, width_};
  }

  // Marks both slots Held and returns the handle naming them.
  std::uint32_t HandOut(int left_slot, int right_slot) noexcept {
    state_[0][left_slot] = State::kHeld;
    state_[1][right_slot] = State::kHeld;
    return static_cast<std::uint32_t>(left_slot) | (static_cast<std::uint32_t>(right_slot) << 4) |
           (static_cast<std::uint32_t>(generation_[0][left_slot]) << 8) |
           (static_cast<std::uint32_t>(generation_[1][right_slot]) << 20);
  }

  Status Release(std::uint32_t handle) noexcept {
    if (handle == 0) return Status(StatusCode::kNotFound, "release of an empty frame");
    const int l = static_cast<int>(handle & 0xfu);
    const int r = static_cast<int>((handle >> 4) & 0xfu);
    const std::uint32_t lg = (handle >> 8) & 0xfffu;
    const std::uint32_t rg = (handle >> 20) & 0xfffu;
    if (l >= slots_ || r >= slots_ || state_[0][l] != State::kHeld || state_[1][r] != State::kHeld ||
        generation_[0][l] != lg || generation_[1][r] != rg) {
      return Status(StatusCode::kNotFound, "frame is unknown, stale or already released");
    }
    Retire(0, l);
    Retire(1, r);
    return Status::Ok();
  }

  // Stream stopped: every slot becomes free; frames still held become stale.
  void FreeAll() noexcept {
    for (int s = 0; s < 2; ++s) {
      for (int i = 0; i < slots_; ++i) {
        if (state_[s][i] != State::kFree) Retire(s, i);
      }
    }
  }

 private:
  void Retire(int side, int slot) noexcept {
    state_[side][slot] = State::kFree;
    // 12-bit generation; skip 0 so a handle is never 0.
    std::uint16_t g = static_cast<std::uint16_t>((generation_[side][slot] + 1u) & 0xfffu);
    generation_[side][slot] = g == 0 ? 1 : g;
  }

  InitBuffer<std::uint8_t> storage_;
  int slots_ = 0;
  int width_ = 0;
  int height_ = 0;
  State state_[2][kMaxSlotsPerSide] = {};
  std::uint16_t generation_[2][kMaxSlotsPerSide] = {};
};

}  // namespace swba::drivers
