// The frame spool (drivers/replay/frame_spool.hpp): written by SpoolWriter,
// played by DatasetReplay like a dataset folder, its counters carried through, every
// damaged header or table refused with a status, and no allocation while playing.
#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/replay/dataset_replay.hpp"
#include "drivers/replay/frame_spool.hpp"
#include "drivers/replay/frame_spool_writer.hpp"
#include "test_support.hpp"

using namespace swba::drivers;
using swba::StatusCode;
using swba::hal::StereoFrame;

namespace {

constexpr int kW = 20, kH = 12;
constexpr std::int64_t kT0 = 5000000000LL, kDt = 50000000LL;  // [ns]

std::uint8_t Pixel(int image, int x, int y) { return static_cast<std::uint8_t>(image * 29 + x * 7 + y * 3); }

// Images 0..5 (left k at 2k, right k at 2k + 1), pairs 0, 1, 2 (image 6 unreferenced);
// pair k has stamps kT0 + k kDt and a right stamp 100 ns later.
std::string WriteSpool(const std::string& path, std::vector<SpoolPair>* pairs_out = nullptr) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0644);
  REQUIRE(fd >= 0);
  SpoolWriter w;
  REQUIRE_OK(w.Begin(fd, kW, kH));
  std::vector<std::uint8_t> img(kW * kH);
  for (int i = 0; i < 7; ++i) {
    for (int y = 0; y < kH; ++y) {
      for (int x = 0; x < kW; ++x) img[static_cast<std::size_t>(y * kW + x)] = Pixel(i, x, y);
    }
    std::uint64_t index = 99;
    REQUIRE_OK(w.AddImage(img.data(), &index));
    CHECK(index == static_cast<std::uint64_t>(i));
  }
  std::vector<SpoolPair> pairs;
  for (int k = 0; k < 3; ++k) {
    const std::uint64_t uk = static_cast<std::uint64_t>(k);
    pairs.push_back(SpoolPair{kT0 + k * kDt, kT0 + k * kDt + 100, uk, uk + 10, 2 * uk, 2 * uk + 1});
  }
  SpoolHeader counts;
  counts.frames_left = 4;
  counts.frames_right = 5;
  counts.unreadable_right = 1;
  counts.unpaired_left = 1;
  REQUIRE_OK(w.Finish(pairs.data(), pairs.size(), counts));
  ::close(fd);
  if (pairs_out != nullptr) *pairs_out = pairs;
  return path;
}

swba::Status OpenSpool(const std::string& path) {
  ReplayConfig c;
  c.kind = DatasetKind::kSpool;
  c.root = path.c_str();
  DatasetReplay replay(c);
  return replay.Open();
}

bool SameImage(const swba::ImageView& v, int image) {
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      if (v.At(x, y) != Pixel(image, x, y)) return false;
    }
  }
  return true;
}

// Overwrites bytes of the file at offset.
void Patch(const std::string& path, std::uint64_t offset, const void* bytes, std::size_t n) {
  const int fd = ::open(path.c_str(), O_RDWR);
  REQUIRE(fd >= 0);
  REQUIRE(::pwrite(fd, bytes, n, static_cast<off_t>(offset)) == static_cast<ssize_t>(n));
  ::close(fd);
}

}  // namespace

TEST_CASE("spool: pairs play with their stamps and images, the writer's counters reach the camera") {
  const std::string path = WriteSpool("test_spool_ok.spool");
  ReplayConfig c;
  c.kind = DatasetKind::kSpool;
  c.root = path.c_str();
  DatasetReplay replay(c);
  REQUIRE_OK(replay.Open());
  REQUIRE(replay.pair_count() == 3);
  CHECK(replay.calibration().width == kW);
  CHECK(replay.calibration().height == kH);
  CHECK(replay.calibration().rate_hz == 20.0);  // 1 / median spacing
  CHECK(replay.frame_interval_ns() == kDt);
  const ReplayStats& rs = replay.replay_stats();
  CHECK(rs.rows_left == 4);
  CHECK(rs.rows_right == 5);
  CHECK(rs.missing_right == 1);
  CHECK(rs.unpaired_left == 1);
  REQUIRE_OK(replay.Configure(replay.NativeConfig()));
  REQUIRE_OK(replay.Start());
  for (int k = 0; k < 3; ++k) {
    StereoFrame f;
    REQUIRE_OK(replay.WaitPair(0, &f));
    CHECK(f.left_meta.timestamp_ns == kT0 + k * kDt);
    CHECK(f.right_meta.timestamp_ns == kT0 + k * kDt + 100);
    CHECK(f.right_meta.sequence == static_cast<std::uint64_t>(k + 10));
    CHECK(SameImage(f.left, 2 * k));
    CHECK(SameImage(f.right, 2 * k + 1));
    REQUIRE_OK(replay.Release(f));
  }
  StereoFrame f;
  CHECK(replay.WaitPair(0, &f).code() == StatusCode::kOutOfRange);
  CHECK(replay.Stats().data_errors == 1);  // the unreadable right frame
}

TEST_CASE("spool: the playback options apply, and playing makes no allocation") {
  const std::string path = WriteSpool("test_spool_play.spool");
  ReplayConfig c;
  c.kind = DatasetKind::kSpool;
  c.root = path.c_str();
  c.loop = true;
  c.playback.order = PlaybackOrder::kReverse;
  DatasetReplay replay(c);
  REQUIRE_OK(replay.Open());
  REQUIRE_OK(replay.Configure(replay.NativeConfig()));
  REQUIRE_OK(replay.Start());
  swba::alloc_guard::NoAllocScope scope;
  bool images_ok = true;
  for (int i = 0; i < 300; ++i) {
    StereoFrame f;
    if (!replay.WaitPair(0, &f).ok()) {
      images_ok = false;
      continue;
    }
    images_ok = images_ok && SameImage(f.left, 2 * (2 - i % 3));  // reverse: pair 2, 1, 0, ...
    (void)replay.Release(f);
  }
  REQUIRE_NO_ALLOCATIONS(scope);
  CHECK(images_ok);
}

TEST_CASE("spool: a damaged spool is refused with a status") {
  SECTION("missing file") { CHECK(OpenSpool("test_spool_none.spool").code() == StatusCode::kNotFound); }
  SECTION("bad magic") {
    const std::string p = WriteSpool("test_spool_magic.spool");
    Patch(p, 0, "XXXX", 4);
    CHECK(OpenSpool(p).code() == StatusCode::kParseError);
  }
  SECTION("truncated file") {
    const std::string p = WriteSpool("test_spool_short.spool");
    REQUIRE(::truncate(p.c_str(), static_cast<off_t>(sizeof(SpoolHeader) + 7 * kW * kH + 10)) == 0);
    CHECK(OpenSpool(p).code() == StatusCode::kParseError);
  }
  SECTION("stamps that do not increase") {
    std::vector<SpoolPair> pairs;
    const std::string p = WriteSpool("test_spool_stamps.spool", &pairs);
    const std::int64_t back = pairs[0].left_ns;
    Patch(p, sizeof(SpoolHeader) + 7 * kW * kH + 2 * sizeof(SpoolPair), &back, sizeof(back));
    const swba::Status s = OpenSpool(p);
    CHECK(s.code() == StatusCode::kParseError);
    CHECK(s.index() == 2);
  }
  SECTION("an image index beyond the spool") {
    const std::string p = WriteSpool("test_spool_index.spool");
    const std::uint64_t beyond = 7;
    Patch(p, sizeof(SpoolHeader) + 7 * kW * kH + sizeof(SpoolPair) + offsetof(SpoolPair, right_image), &beyond,
          sizeof(beyond));
    const swba::Status s = OpenSpool(p);
    CHECK(s.code() == StatusCode::kParseError);
    CHECK(s.index() == 1);
  }
  SECTION("a size out of range") {
    const std::string p = WriteSpool("test_spool_size.spool");
    const std::uint32_t huge = 100000;
    Patch(p, offsetof(SpoolHeader, width), &huge, sizeof(huge));
    CHECK(OpenSpool(p).code() == StatusCode::kParseError);
  }
}
