// Fuzz target: V4L2 buffer -> 8-bit grey conversion (drivers/linux/pixel_convert.hpp), every
// pixel format. Input: byte 0 the format (modulo the count of hal::kPixelFormats, in their
// order: GREY, Y10, Y16, YUYV, Y10P, Y12, Y16_BE and the four 8-bit Bayer), bytes 1-2 width and 3-4
// height (little-endian, 1..512 used), byte 5 the line padding (bit 7 set: bytes 6-13 are a
// raw 64-bit bytes_per_line instead, as a broken driver could report), then the frame bytes.
// Invariants: a conversion is accepted exactly when the frame holds the rows its format
// needs; an accepted one matches a per-pixel reference and writes only the image's own
// pixels (the stride gap and guard rows keep their fill); the source is never read past its
// end (ASan: the frame bytes are exactly the fuzz input's tail).
#include <vector>

#include "drivers/linux/pixel_convert.hpp"
#include "fuzz_util.hpp"

namespace {

constexpr std::uint8_t kFill = 0x5A;

// The bytes a line of `w` pixels needs, written out apart from the converter's own.
std::size_t LineBytes(swba::hal::PixelFormat f, std::size_t w) {
  using swba::hal::PixelFormat;
  switch (f) {
    case PixelFormat::kGrey8:
    case PixelFormat::kBayerRggb8:
    case PixelFormat::kBayerBggr8:
    case PixelFormat::kBayerGrbg8:
    case PixelFormat::kBayerGbrg8: return w;
    case PixelFormat::kY10p: return 5 * (w / 4) + w % 4;  // the last group's remainder byte is not read
    default: return 2 * w;
  }
}

// Pixel (x, y) of the frame as 8-bit grey.
std::uint8_t Reference(swba::hal::PixelFormat f, const std::uint8_t* src, std::size_t bpl, std::size_t x, std::size_t y,
                       std::size_t w, std::size_t h) {
  using swba::hal::PixelFormat;
  const std::uint8_t* row = src + y * bpl;
  const std::uint8_t* px2 = row + 2 * x;
  switch (f) {
    case PixelFormat::kGrey8: return row[x];
    case PixelFormat::kY10: return static_cast<std::uint8_t>(((px2[0] | (px2[1] << 8)) & 0x3ff) >> 2);
    case PixelFormat::kY12: return static_cast<std::uint8_t>(((px2[0] | (px2[1] << 8)) & 0xfff) >> 4);
    case PixelFormat::kY16: return px2[1];
    case PixelFormat::kY16Be: return px2[0];
    case PixelFormat::kYuyv: return px2[0];
    case PixelFormat::kY10p: return row[5 * (x / 4) + x % 4];
    default: break;
  }
  // Bayer: RGGB/BGGR green where x + y is odd, GRBG/GBRG where it is even.
  const bool green_even = f == PixelFormat::kBayerGrbg8 || f == PixelFormat::kBayerGbrg8;
  if (((x + y) % 2 == 0) == green_even) return row[x];
  unsigned sum = 0, n = 0;
  if (x > 0) sum += row[x - 1], ++n;
  if (x + 1 < w) sum += row[x + 1], ++n;
  if (y > 0) sum += src[(y - 1) * bpl + x], ++n;
  if (y + 1 < h) sum += src[(y + 1) * bpl + x], ++n;
  return n == 0 ? row[x] : static_cast<std::uint8_t>((sum + n / 2) / n);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 6) return 0;
  constexpr std::size_t kCount = sizeof(swba::hal::kPixelFormats) / sizeof(swba::hal::kPixelFormats[0]);
  const swba::hal::PixelFormat format = swba::hal::kPixelFormats[data[0] % kCount];
  const int width = 1 + (data[1] | (data[2] << 8)) % 512;
  const int height = 1 + (data[3] | (data[4] << 8)) % 512;
  const std::size_t min_line = LineBytes(format, static_cast<std::size_t>(width));
  std::size_t bytes_per_line = 0;
  std::size_t header = 6;
  if ((data[5] & 0x80u) != 0) {
    if (size < 14) return 0;
    for (int i = 0; i < 8; ++i) bytes_per_line |= static_cast<std::size_t>(data[6 + i]) << (8 * i);
    header = 14;
  } else {
    bytes_per_line = min_line + (data[5] & 0x7fu);
  }
  // The frame: an exactly sized copy, so any read past its end is an ASan report.
  const std::size_t src_bytes = size - header;
  std::vector<std::uint8_t> frame(data + header, data + size);
  const std::uint8_t* src = src_bytes > 0 ? frame.data() : data + header;  // non-null even when empty

  // Output with a stride gap of 3 and a guard row above and below.
  const int stride = width + 3;
  const std::size_t rows = static_cast<std::size_t>(height) + 2;
  std::vector<std::uint8_t> out(rows * static_cast<std::size_t>(stride), kFill);
  const swba::MutableImageView view{out.data() + stride, width, height, stride};
  const swba::Status s = swba::drivers::ConvertToGrey(format, src, src_bytes, bytes_per_line, view);

  const std::size_t h = static_cast<std::size_t>(height);
  // Without overflow: the frame must hold (h - 1) full lines plus one line of pixels.
  const bool fits = bytes_per_line >= min_line && src_bytes >= min_line &&
                    (h == 1 || bytes_per_line <= (src_bytes - min_line) / (h - 1));
  FUZZ_CHECK(s.ok() == fits, "accepted=%d but the frame %s (%zu bytes, %zu per line, %dx%d)", s.ok() ? 1 : 0,
             fits ? "fits" : "does not fit", src_bytes, bytes_per_line, width, height);
  swba::fuzz::Note("format %s, %dx%d, %zu bytes per line: %s", swba::hal::PixelFormatName(format), width, height,
                   bytes_per_line, s.ok() ? "converted" : s.message());
  if (!s.ok()) {
    for (std::uint8_t v : out) FUZZ_CHECK(v == kFill, "a refused conversion wrote output");
    return 0;
  }
  for (std::size_t y = 0; y < rows; ++y) {
    for (int x = 0; x < stride; ++x) {
      const std::uint8_t v = out[y * static_cast<std::size_t>(stride) + static_cast<std::size_t>(x)];
      if (y == 0 || y == rows - 1 || x >= width) {
        FUZZ_CHECK(v == kFill, "wrote outside the image at row %zu col %d", y, x);
        continue;
      }
      const std::uint8_t ref = Reference(format, src, bytes_per_line, static_cast<std::size_t>(x), y - 1,
                                         static_cast<std::size_t>(width), h);
      FUZZ_CHECK(v == ref, "pixel (%d, %zu) = %u, expected %u", x, y - 1, v, ref);
    }
  }
  return 0;
}
