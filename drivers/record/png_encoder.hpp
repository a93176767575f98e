// PngEncoder: 8-bit grey images encoded to PNG in memory without touching the heap.
//
// libspng with the same bump arena as the replay's decoder (drivers/support/spng_arena.hpp):
// every allocation of spng and of its deflate stream comes from a block allocated at Init
// and rewound per image. The PNG bytes are streamed into an output buffer sized at Init for
// the worst case (stored deflate blocks: the raw rows, their filter bytes and the block and
// chunk headers), so no image can overflow it. The caller writes the buffer out.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "drivers/support/init_buffer.hpp"
#include "drivers/support/spng_arena.hpp"

struct spng_ctx;  // <spng.h>

namespace swba::drivers {

class PngEncoder {
 public:
  static constexpr std::size_t kDefaultArenaBytes = 1u << 20;
  static constexpr int kMaxLevel = 9;

  // Largest PNG an image of this size can encode to [bytes].
  static std::size_t WorstCaseBytes(int width, int height) noexcept;

  // Allocates the arena and the output buffer for images up to max_width x max_height.
  // `level`: zlib compression level 0 (stored) .. 9 (smallest, slowest).
  Status Init(int max_width, int max_height, int level, std::size_t arena_bytes = kDefaultArenaBytes) noexcept;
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
  int max_width_ = 0, max_height_ = 0, level_ = 1;
  bool overflow_ = false;
};

}  // namespace swba::drivers
