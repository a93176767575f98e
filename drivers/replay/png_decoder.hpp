// PngDecoder: 8-bit grey PNG files decoded into caller buffers without touching the heap.
//
// Why libspng (Debian's libspng-dev) rather than libpng: spng_ctx_new2 takes the allocator
// (malloc/realloc/calloc/free) from the caller, and every allocation spng and its inflate
// stream make goes through it. Here that allocator is a bump arena allocated once at Init,
// rewound for each image (drivers/support/spng_arena.hpp, shared with the recorder's
// encoder): decoding per frame makes zero heap calls (the allocation guard
// proves it). libpng can take custom allocators too, but reports errors by longjmp, which
// sits badly with C++ destructors; spng returns error codes, and it is small and fast.
// Files are read with open/read into a buffer sized at Init (stdio's fopen allocates).
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"
#include "drivers/support/spng_arena.hpp"

namespace swba::drivers {

class PngDecoder {
 public:
  static constexpr std::size_t kDefaultArenaBytes = 1u << 20;

  // Allocates the file buffer and the decoder arena.
  Status Init(std::size_t max_file_bytes, std::size_t arena_bytes = kDefaultArenaBytes) noexcept;
  // Reads the image size from the PNG header without decoding.
  Status ReadSize(const char* path, int* width, int* height) noexcept;
  // Decodes an 8-bit grey PNG into `out` (its size must match the file's; stride == width).
  Status Decode(const char* path, MutableImageView out) noexcept;
  // Largest arena use seen [bytes]: how close Init's budget is.
  std::size_t arena_high_water() const noexcept { return arena_high_water_; }

  // The arena spng allocates from (drivers/support/spng_arena.hpp).
  using Arena = SpngArena;

 private:
  Status ReadFile(const char* path, std::size_t* size) noexcept;

  InitBuffer<std::uint8_t> file_;
  InitBuffer<std::uint8_t> arena_storage_;
  Arena arena_;
  std::size_t arena_high_water_ = 0;
};

}  // namespace swba::drivers
