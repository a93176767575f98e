#include "png_reader.hpp"

#include <cstdio>
#include <spng.h>

namespace swba::test {

bool ReadPngGrey(const std::string& path, GreyImage* out, std::string* error) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    *error = "cannot open " + path;
    return false;
  }
  spng_ctx* ctx = spng_ctx_new(0);
  bool ok = false;
  do {
    if (spng_set_png_file(ctx, f) != 0) { *error = "spng_set_png_file"; break; }
    spng_ihdr ihdr{};
    if (int r = spng_get_ihdr(ctx, &ihdr); r != 0) { *error = spng_strerror(r); break; }
    const bool grey8 = ihdr.color_type == SPNG_COLOR_TYPE_GRAYSCALE && ihdr.bit_depth == 8;
    const int fmt = grey8 ? SPNG_FMT_G8 : SPNG_FMT_RGB8;
    std::size_t size = 0;
    if (int r = spng_decoded_image_size(ctx, fmt, &size); r != 0) { *error = spng_strerror(r); break; }
    std::vector<std::uint8_t> buf(size);
    if (int r = spng_decode_image(ctx, buf.data(), size, fmt, 0); r != 0) { *error = spng_strerror(r); break; }
    out->width = static_cast<int>(ihdr.width);
    out->height = static_cast<int>(ihdr.height);
    if (grey8) {
      out->pixels = std::move(buf);
    } else {
      out->pixels.resize(static_cast<std::size_t>(out->width) * static_cast<std::size_t>(out->height));
      for (std::size_t i = 0; i < out->pixels.size(); ++i) {
        const int r = buf[3 * i], g = buf[3 * i + 1], b = buf[3 * i + 2];
        out->pixels[i] = static_cast<std::uint8_t>((77 * r + 150 * g + 29 * b + 128) >> 8);
      }
    }
    ok = true;
  } while (false);
  spng_ctx_free(ctx);
  std::fclose(f);
  return ok;
}

}  // namespace swba::test
