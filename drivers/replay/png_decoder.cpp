#include "drivers/replay/png_decoder.hpp"

#include <errno.h>
#include <fcntl.h>
#include <spng.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstring>

#include "drivers/support/spng_arena.hpp"

namespace swba::drivers {
Status PngDecoder::Init(std::size_t max_file_bytes, std::size_t arena_bytes) noexcept {
  SWBA_RETURN_IF_ERROR(file_.Allocate(max_file_bytes));
  SWBA_RETURN_IF_ERROR(arena_storage_.Allocate(arena_bytes));
  arena_.base = arena_storage_.data();
  arena_.capacity = arena_bytes;
  return Status::Ok();
}

Status PngDecoder::ReadFile(const char* path, std::size_t* size) noexcept {
  if (file_.data() == nullptr) return Status(StatusCode::kFailedPrecondition, "PNG decoder not initialised");
  int fd;
  do {
    fd = ::open(path, O_RDONLY | O_CLOEXEC);
  } while (fd < 0 && errno == EINTR);
  if (fd < 0) {
    return Status(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError,
                  errno == ENOENT ? "image file does not exist" : "cannot open image file");
  }
  std::size_t total = 0;
  for (;;) {
    if (total == file_.size()) {
      ::close(fd);
      return Status(StatusCode::kCapacityExceeded, "image file larger than the read buffer");
    }
    const ssize_t n = ::read(fd, file_.data() + total, file_.size() - total);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      ::close(fd);
      return Status(StatusCode::kIoError, "read of image file failed");
    }
    if (n == 0) break;
    total += static_cast<std::size_t>(n);
  }
  ::close(fd);
  *size = total;
  return Status::Ok();
}

Status PngDecoder::ReadSize(const char* path, int* width, int* height) noexcept {
  std::size_t size = 0;
  SWBA_RETURN_IF_ERROR(ReadFile(path, &size));
  SpngArenaScope scope(&arena_);
  spng_alloc alloc;
  SpngArenaAllocator(&alloc);
  spng_ctx* ctx = spng_ctx_new2(&alloc, 0);
  if (ctx == nullptr) return Status(StatusCode::kCapacityExceeded, "PNG arena too small for a context");
  Status status = Status::Ok();
  spng_ihdr ihdr{};
  if (spng_set_png_buffer(ctx, file_.data(), size) != 0 || spng_get_ihdr(ctx, &ihdr) != 0) {
    status = Status(StatusCode::kParseError, "not a PNG file (bad header)");
  } else {
    *width = static_cast<int>(ihdr.width);
    *height = static_cast<int>(ihdr.height);
  }
  spng_ctx_free(ctx);
  return status;
}

Status PngDecoder::Decode(const char* path, MutableImageView out) noexcept {
  std::size_t size = 0;
  SWBA_RETURN_IF_ERROR(ReadFile(path, &size));
  SpngArenaScope scope(&arena_);
  spng_alloc alloc;
  SpngArenaAllocator(&alloc);
  spng_ctx* ctx = spng_ctx_new2(&alloc, 0);
  if (ctx == nullptr) return Status(StatusCode::kCapacityExceeded, "PNG arena too small for a context");
  Status status = Status::Ok();
  spng_ihdr ihdr{};
  std::size_t decoded = 0;
  if (spng_set_png_buffer(ctx, file_.data(), size) != 0 || spng_get_ihdr(ctx, &ihdr) != 0) {
    status = Status(StatusCode::kParseError, "not a PNG file (bad header)");
  } else if (ihdr.color_type != SPNG_COLOR_TYPE_GRAYSCALE || ihdr.bit_depth != 8) {
    status = Status(StatusCode::kNotSupported, "only 8-bit grey PNGs are replayed");
  } else if (static_cast<int>(ihdr.width) != out.width || static_cast<int>(ihdr.height) != out.height ||
             out.stride != out.width) {
    status = Status(StatusCode::kInvalidArgument, "PNG size differs from the configured size");
  } else if (spng_decoded_image_size(ctx, SPNG_FMT_G8, &decoded) != 0 ||
             decoded != static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height)) {
    status = Status(StatusCode::kParseError, "unexpected decoded PNG size");
  } else {
    const int r = spng_decode_image(ctx, out.data, decoded, SPNG_FMT_G8, 0);
    if (r != 0) {
      status = arena_.exhausted ? Status(StatusCode::kCapacityExceeded, "PNG arena exhausted while decoding")
                                : Status(StatusCode::kDataLoss, "corrupt or truncated PNG data");
    }
  }
  spng_ctx_free(ctx);
  if (arena_.high_water > arena_high_water_) arena_high_water_ = arena_.high_water;
  return status;
}

}  // namespace swba::drivers
