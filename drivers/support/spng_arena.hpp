// SpngArena: the bump allocator libspng (and the zlib stream inside it) allocates from, so
// that decoding and encoding a PNG make no heap call after Init.
//
// spng_ctx_new2 takes plain-function allocators without a user pointer: the arena in use
// is found through a thread-local pointer that SpngArenaScope sets for one image and
// clears afterwards. One arena per thread (the replay's decoder on the loop thread, the
// recorder's encoder on its writer thread); each scope rewinds it.
#pragma once

#include <cstddef>
#include <cstdint>

struct spng_alloc;  // <spng.h>

namespace swba::drivers {

struct SpngArena {
  std::uint8_t* base = nullptr;
  std::size_t capacity = 0;    // [bytes]
  std::size_t used = 0;        // [bytes]
  std::size_t last_block = 0;  // offset of the most recent block's header
  std::size_t high_water = 0;  // largest `used` seen [bytes]
  bool exhausted = false;      // an allocation was refused since the scope opened
};

// The allocator functions for spng_ctx_new2, valid while a scope is open on this thread.
void SpngArenaAllocator(spng_alloc* out) noexcept;

// Rewinds `arena` and makes it this thread's allocator until the scope ends.
class SpngArenaScope {
 public:
  explicit SpngArenaScope(SpngArena* arena) noexcept;
  ~SpngArenaScope();
  SpngArenaScope(const SpngArenaScope&) = delete;
  SpngArenaScope& operator=(const SpngArenaScope&) = delete;
};

}  // namespace swba::drivers
