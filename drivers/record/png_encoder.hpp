// PngEncoder: 8-bit grey images encoded to PNG in memory without touching the heap.
//
// libspng with the same bump arena as the replay's decoder (drivers/support/spng_arena.hpp):
// every allocation of spng and of its deflate stream comes from a block allocated at Init
// and rewound per image. The PNG bytes are streamed into an output buffer sized at Init for
// the worst case (stored deflate blocks: the raw rows, their filter bytes and the block and
// chunk headers), so no image can overflow it. The caller writes the buffer out.
//
// Compression (lossless in every mode), measured on a EuRoC V1_01 752x480 image, x86-64
// host, thread CPU time per image (PngCompression):
//   kNone   stored deflate blocks                      0.5 ms  362 KB
//   kFast   "up" filter, zlib level 1, Z_RLE           3.3 ms  199 KB
//   kSmall  adaptive filters (spng's default), Z_RLE   8.0 ms  177 KB
// spng's defaults (adaptive filters, zlib's default strategy) take 9.3 ms for 205 KB at
// level 1 and 13.8 ms for 212 KB at level 6 with the "up" filter: run-length matching
// suits camera rows better than zlib's general search, at any level.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"
#include "drivers/support/spng_arena.hpp"

struct spng_ctx;  // <spng.h>

namespace swba::drivers {

enum class PngCompression : std::uint8_t { kNone, kFast, kSmall };
const char* PngCompressionName(PngCompression c) noexcept;

class PngEncoder {
 public:
  static constexpr std::size_t kDefaultArenaBytes = 1u << 20;

  // Largest PNG an image of this size can encode to [bytes].
  static std::size_t WorstCaseBytes(int width, int height) noexcept;

  // Allocates the arena and the output buffer for images up to max_width x max_height.
  Status Init(int max_width, int max_height, PngCompression compression,
              std::size_t arena_bytes = kDefaultArenaBytes) noexcept;
  // Encodes `image` (8-bit grey, any stride); on success data()/size() hold the PNG file.
  Status Encode(const ImageView& image) noexcept;
  const std::uint8_t* data() const noexcept { return out_.data(); }
  std::size_t size() const noexcept { return used_; }
  // Largest arena use seen [bytes]: how close Init's budget is.
  std::size_t arena_high_water() const noexcept { return arena_.high_water; }

 private:
  static int Write(spng_ctx* ctx, void* user, void* src, std::size_t length);

  InitBuffer<std::uint8_t> out_;
  InitBuffer<std::uint8_t> arena_storage_;
  SpngArena arena_;
  std::size_t used_ = 0;
  int max_width_ = 0, max_height_ = 0;
  PngCompression compression_ = PngCompression::kFast;
  bool overflow_ = false;
};

}  // namespace swba::drivers
