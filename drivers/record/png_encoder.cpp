#include "drivers/record/png_encoder.hpp"

#include <spng.h>

#include <cstring>

namespace swba::drivers {

const char* PngCompressionName(PngCompression c) noexcept {
  switch (c) {
    case PngCompression::kNone: return "none";
    case PngCompression::kFast: return "fast";
    case PngCompression::kSmall: return "small";
  }
  return "?";
}

std::size_t PngEncoder::WorstCaseBytes(int width, int height) noexcept {
  // Deflate's stored blocks: 5 bytes per block of at most 65535; zlib adds 2 + 4 bytes; the
  // PNG signature, IHDR, IEND and one IDAT header per write of spng (at most one per row).
  const std::size_t raw = (static_cast<std::size_t>(width) + 1) * static_cast<std::size_t>(height);
  return raw + 5 * (raw / 16383 + 1) + 64 + 12 * static_cast<std::size_t>(height) + 4096;
}

Status PngEncoder::Init(int max_width, int max_height, PngCompression compression, std::size_t arena_bytes) noexcept {
  if (max_width <= 0 || max_height <= 0 || max_width > 8192 || max_height > 8192) {
    return Status(StatusCode::kInvalidArgument, "image size must be in [1, 8192] px", "width");
  }
  SWBA_RETURN_IF_ERROR(out_.Allocate(WorstCaseBytes(max_width, max_height)));
  SWBA_RETURN_IF_ERROR(arena_storage_.Allocate(arena_bytes));
  arena_ = SpngArena{};
  arena_.base = arena_storage_.data();
  arena_.capacity = arena_bytes;
  max_width_ = max_width;
  max_height_ = max_height;
  compression_ = compression;
  return Status::Ok();
}

int PngEncoder::Write(spng_ctx* ctx, void* user, void* src, std::size_t length) {
  (void)ctx;
  PngEncoder* self = static_cast<PngEncoder*>(user);
  if (length > self->out_.size() - self->used_) {
    self->overflow_ = true;
    return SPNG_IO_ERROR;
  }
  std::memcpy(self->out_.data() + self->used_, src, length);
  self->used_ += length;
  return 0;
}

Status PngEncoder::Encode(const ImageView& image) noexcept {
  if (out_.data() == nullptr) return Status(StatusCode::kFailedPrecondition, "PNG encoder not initialised");
  if (image.empty() || image.width > max_width_ || image.height > max_height_ || image.stride < image.width) {
    return Status(StatusCode::kInvalidArgument, "image larger than the encoder was sized for (or empty)");
  }
  used_ = 0;
  overflow_ = false;
  SpngArenaScope scope(&arena_);
  spng_alloc alloc;
  SpngArenaAllocator(&alloc);
  spng_ctx* ctx = spng_ctx_new2(&alloc, SPNG_CTX_ENCODER);
  if (ctx == nullptr) return Status(StatusCode::kCapacityExceeded, "PNG arena too small for a context");
  spng_ihdr ihdr{};
  ihdr.width = static_cast<std::uint32_t>(image.width);
  ihdr.height = static_cast<std::uint32_t>(image.height);
  ihdr.bit_depth = 8;
  ihdr.color_type = SPNG_COLOR_TYPE_GRAYSCALE;
  int r = spng_set_png_stream(ctx, &PngEncoder::Write, this);
  if (r == 0) r = spng_set_ihdr(ctx, &ihdr);
  // Z_RLE = 3 and Z_DEFAULT_STRATEGY = 0 of zlib.h (spng passes them through).
  if (r == 0) r = spng_set_option(ctx, SPNG_IMG_COMPRESSION_LEVEL, compression_ == PngCompression::kNone ? 0 : 1);
  if (r == 0 && compression_ != PngCompression::kNone) r = spng_set_option(ctx, SPNG_IMG_COMPRESSION_STRATEGY, 3);
  if (r == 0 && compression_ == PngCompression::kFast) r = spng_set_option(ctx, SPNG_FILTER_CHOICE, SPNG_FILTER_CHOICE_UP);
  if (r == 0 && compression_ == PngCompression::kNone) r = spng_set_option(ctx, SPNG_FILTER_CHOICE, SPNG_DISABLE_FILTERING);
  // Rows one at a time: the caller's stride need not equal the width.
  if (r == 0) r = spng_encode_image(ctx, nullptr, 0, SPNG_FMT_PNG, SPNG_ENCODE_PROGRESSIVE | SPNG_ENCODE_FINALIZE);
  for (int y = 0; r == 0 && y < image.height; ++y) {
    r = spng_encode_row(ctx, image.Row(y), static_cast<std::size_t>(image.width));
  }
  // The last row returns SPNG_EOI: the image is complete (and finalized).
  Status status = Status::Ok();
  if (r != SPNG_EOI) {
    status = arena_.exhausted ? Status(StatusCode::kCapacityExceeded, "PNG arena exhausted while encoding")
             : overflow_      ? Status(StatusCode::kCapacityExceeded, "PNG larger than the output buffer")
                              : Status(StatusCode::kInvalidArgument, "PNG encoding failed");
  }
  spng_ctx_free(ctx);
  if (!status.ok()) used_ = 0;
  return status;
}

}  // namespace swba::drivers
