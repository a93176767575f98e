// Fuzz target: the replay's PNG decoder (drivers/replay/png_decoder: libspng on a bump arena).
// Input: the bytes of a PNG file. Invariants: a header that reads gives the size, and a
// decode at any other size is refused; an accepted decode fills exactly width x height bytes
// (guard bytes around the image stay untouched) and decoding again gives the same pixels;
// the arena never grows past its capacity.
#include <algorithm>
#include <vector>

#include "drivers/replay/png_decoder.hpp"
#include "fuzz_util.hpp"

namespace {
constexpr std::size_t kGuard = 64;
constexpr std::uint8_t kGuardByte = 0xA5;
constexpr std::size_t kMaxPixels = 1u << 20;  // what the arena below can hold (a 1 MB grey image)
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = swba::fuzz::TempPath("image.png");
  static swba::drivers::PngDecoder* decoder = nullptr;
  static constexpr std::size_t kMaxFile = 1u << 20;
  if (decoder == nullptr) {
    decoder = new swba::drivers::PngDecoder;
    FUZZ_CHECK(decoder->Init(kMaxFile, swba::drivers::PngDecoder::kDefaultArenaBytes).ok(), "init");
  }
  if (size >= kMaxFile) return 0;
  swba::fuzz::WriteFile(path, std::string(reinterpret_cast<const char*>(data), size));

  int w = 0, h = 0;
  if (!decoder->ReadSize(path.c_str(), &w, &h).ok()) return 0;
  FUZZ_CHECK(decoder->arena_high_water() <= swba::drivers::PngDecoder::kDefaultArenaBytes, "arena");
  if (w <= 0 || h <= 0 || static_cast<std::size_t>(w) * static_cast<std::size_t>(h) > kMaxPixels) {
    // Too large to allocate here; a decode into a small buffer must still be refused.
    std::vector<std::uint8_t> small(16);
    const swba::Status s = decoder->Decode(path.c_str(), swba::MutableImageView{small.data(), 4, 4, 4});
    FUZZ_CHECK(!s.ok() || (w == 4 && h == 4), "a %dx%d PNG decoded into 4x4", w, h);
    return 0;
  }
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  std::vector<std::uint8_t> buffer(n + 2 * kGuard, kGuardByte);
  const swba::MutableImageView out{buffer.data() + kGuard, w, h, w};
  const swba::Status s = decoder->Decode(path.c_str(), out);
  for (std::size_t i = 0; i < kGuard; ++i) {
    FUZZ_CHECK(buffer[i] == kGuardByte && buffer[kGuard + n + i] == kGuardByte, "write outside the image");
  }
  FUZZ_CHECK(decoder->arena_high_water() <= swba::drivers::PngDecoder::kDefaultArenaBytes, "arena");
  // A wrong size is refused before decoding.
  std::vector<std::uint8_t> other(n + static_cast<std::size_t>(h) + 1);
  const swba::Status wrong = decoder->Decode(path.c_str(), swba::MutableImageView{other.data(), w + 1, h, w + 1});
  FUZZ_CHECK(!wrong.ok(), "a %dx%d PNG decoded at %dx%d", w, h, w + 1, h);
  swba::fuzz::Note("%dx%d: %s", w, h, s.ok() ? "decoded" : s.message());
  if (!s.ok()) return 0;
  std::vector<std::uint8_t> again(n);
  FUZZ_CHECK(decoder->Decode(path.c_str(), swba::MutableImageView{again.data(), w, h, w}).ok(), "second decode");
  FUZZ_CHECK(std::equal(again.begin(), again.end(), buffer.begin() + kGuard), "decoding is not deterministic");
  return 0;
}
