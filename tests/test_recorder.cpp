// The recorder's parts (drivers/record): the PNG encoder against the replay's decoder, the
// queue's drop-oldest policy and its two threads, and the folder a write failure leaves.
#include <sys/mount.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include "drivers/record/pair_recorder.hpp"
#include "drivers/replay/png_decoder.hpp"
#include "record_test_util.hpp"
#include "test_length.hpp"
#include "test_support.hpp"

using namespace swba;
using namespace swba::drivers;
using swba::test::FaultyStorage;
namespace fs = std::filesystem;

namespace {

// A textured image that depends on (index, side): gradients, a checker and noise.
void FillImage(std::uint64_t index, int side, std::vector<std::uint8_t>* px, int width, int height, int stride) {
  px->assign(static_cast<std::size_t>(stride) * static_cast<std::size_t>(height), 0xAB);
  std::uint64_t s = index * 2654435761ull + static_cast<std::uint64_t>(side) * 97 + 1;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      s = s * 6364136223846793005ull + 1442695040888963407ull;
      const int noise = static_cast<int>((s >> 59) & 7);
      const int v = (x + 2 * y + static_cast<int>(index * 3)) % 200 + (((x / 8 + y / 8) & 1) != 0 ? 40 : 0) + noise;
      (*px)[static_cast<std::size_t>(y) * static_cast<std::size_t>(stride) + static_cast<std::size_t>(x)] =
          static_cast<std::uint8_t>(v);
    }
  }
}

struct SyntheticPair {
  std::vector<std::uint8_t> left, right;
  hal::StereoFrame frame;
};

SyntheticPair MakePair(std::uint64_t index, int width, int height) {
  SyntheticPair p;
  FillImage(index, 0, &p.left, width, height, width);
  FillImage(index, 1, &p.right, width, height, width);
  p.frame.left = ImageView{p.left.data(), width, height, width};
  p.frame.right = ImageView{p.right.data(), width, height, width};
  p.frame.left_meta.timestamp_ns = 1000000000 + static_cast<std::int64_t>(index) * 50000000;
  p.frame.right_meta.timestamp_ns = p.frame.left_meta.timestamp_ns + 30000;
  p.frame.left_meta.sequence = p.frame.right_meta.sequence = index;
  p.frame.triggered = true;
  p.frame.trigger_sequence = index;
  p.frame.trigger_time_ns = p.frame.left_meta.timestamp_ns - 100000;
  p.frame.pair_index = index;
  return p;
}

PairRecorderConfig SmallConfig(const std::string& dir, int width, int height, int slots) {
  PairRecorderConfig c;
  c.directory = dir.c_str();
  c.queue_slots = slots;
  c.width = width;
  c.height = height;
  for (EurocCameraInfo& cam : c.cameras) {
    cam.width = width;
    cam.height = height;
    cam.intrinsics[0] = cam.intrinsics[1] = 50.0;
    cam.intrinsics[2] = 0.5 * width;
    cam.intrinsics[3] = 0.5 * height;
  }
  c.cameras[1].T_BS[3] = 0.1;  // the right camera 10 cm along the left's x axis
  return c;
}

// Offers pairs [0, n), waiting for a free slot before each (nothing dropped) unless the
// recording already ended. Returns the digests offered.
std::vector<test::PairDigest> OfferAll(PairRecorder* rec, std::uint64_t n, int width, int height) {
  std::vector<test::PairDigest> offered;
  for (std::uint64_t i = 0; i < n; ++i) {
    const SyntheticPair p = MakePair(i, width, height);
    while (rec->free_slots() == 0 && rec->end() == RecordEnd::kRecording) std::this_thread::yield();
    (void)rec->Offer(p.frame, nullptr);
    offered.push_back(test::DigestOf(p.frame));
  }
  return offered;
}

}  // namespace

TEST_CASE("PNG encoder: every compression decodes to the same pixels through the replay's decoder, no heap") {
  const int w = 97, h = 61, stride = 128;  // odd size, padded rows
  std::vector<std::uint8_t> px;
  FillImage(7, 0, &px, w, h, stride);
  const ImageView image{px.data(), w, h, stride};
  PngDecoder decoder;
  REQUIRE_OK(decoder.Init(PngEncoder::WorstCaseBytes(w, h)));
  const std::string dir = test::FreshDir("png");
  fs::create_directories(dir);
  const std::string path = dir + "/x.png";
  std::vector<std::uint8_t> back(static_cast<std::size_t>(w) * static_cast<std::size_t>(h));
  std::size_t sizes[3] = {};
  for (PngCompression mode : {PngCompression::kNone, PngCompression::kFast, PngCompression::kSmall}) {
    PngEncoder enc;
    REQUIRE_OK(enc.Init(w, h, mode));
    {
      alloc_guard::NoAllocScope scope;
      for (int k = 0; k < 20; ++k) REQUIRE(enc.Encode(image).ok());
      scope.Close();
      CHECK(scope.Allocations() == 0);
    }
    INFO(PngCompressionName(mode) << ": " << enc.size() << " bytes, arena high water " << enc.arena_high_water());
    sizes[static_cast<int>(mode)] = enc.size();
    CHECK(enc.size() <= PngEncoder::WorstCaseBytes(w, h));
    CHECK(enc.arena_high_water() < PngEncoder::kDefaultArenaBytes);
    {
      std::ofstream f(path, std::ios::binary);
      f.write(reinterpret_cast<const char*>(enc.data()), static_cast<std::streamsize>(enc.size()));
    }
    REQUIRE_OK(decoder.Decode(path.c_str(), MutableImageView{back.data(), w, h, w}));
    for (int y = 0; y < h; ++y) REQUIRE(std::memcmp(back.data() + y * w, px.data() + y * stride, static_cast<std::size_t>(w)) == 0);
  }
  // Stored is the raw size plus headers; both compressions are smaller.
  CHECK(sizes[0] > static_cast<std::size_t>(w * h));
  CHECK(sizes[1] < sizes[0]);
  CHECK(sizes[2] < sizes[0]);
  // Too large for what the encoder was sized for: refused, not overrun.
  PngEncoder small;
  REQUIRE_OK(small.Init(32, 32, PngCompression::kFast));
  CHECK(small.Encode(image).code() == StatusCode::kInvalidArgument);
  fs::remove_all(dir);
}

TEST_CASE("record queue: GIVEN no consumer WHEN more pairs come than slots THEN the oldest are dropped, counted") {
  const int w = 16, h = 8;
  RecordQueue q;
  REQUIRE_OK(q.Allocate(4, w, h));
  for (std::uint64_t i = 0; i < 7; ++i) CHECK(q.Offer(MakePair(i, w, h).frame, nullptr));
  const RecordQueueCounters c = q.counters();
  CHECK(c.offered == 7);
  CHECK(c.dropped_oldest == 3);
  CHECK(q.free_slots() == 0);
  // The consumer gets the newest four, oldest first, intact.
  for (std::uint64_t want = 3; want < 7; ++want) {
    RecordedPair* p = q.Take(0);
    REQUIRE(p != nullptr);
    CHECK(p->sequence == want);
    const SyntheticPair ref = MakePair(want, w, h);
    CHECK(p->left_meta.timestamp_ns == ref.frame.left_meta.timestamp_ns);
    CHECK(std::memcmp(p->left.data, ref.left.data(), ref.left.size()) == 0);
    CHECK(std::memcmp(p->right.data, ref.right.data(), ref.right.size()) == 0);
    q.Done(p);
  }
  CHECK(q.Take(0) == nullptr);
  CHECK(q.free_slots() == 4);
  // A pair of another size is refused (counted), never copied out of bounds.
  CHECK_FALSE(q.Offer(MakePair(0, w + 1, h).frame, nullptr));
  CHECK(q.counters().refused == 1);
  CHECK(q.Allocate(1, w, h).code() == StatusCode::kInvalidArgument);
}

TEST_CASE("record queue: a producer faster than its consumer: order kept, nothing torn, every pair accounted for") {
  const int w = 32, h = 4, slots = 3;
  RecordQueue q;
  REQUIRE_OK(q.Allocate(slots, w, h));
  const std::uint64_t n = test::Frames(20000, 5000, 1000);
  std::atomic<bool> done{false}, running{false};
  std::uint64_t taken = 0, torn = 0, disorder = 0;
  std::thread consumer([&] {
    running.store(true);
    std::uint64_t last = 0;
    bool first = true;
    for (;;) {
      RecordedPair* p = q.Take(1000000);
      if (p == nullptr) {
        if (done.load()) break;
        continue;
      }
      // Every pixel of pair k is k's low byte: a copy torn by the producer would show.
      const std::uint8_t v = static_cast<std::uint8_t>(p->sequence);
      for (int i = 0; i < w * h; ++i) torn += (p->left.data[i] != v || p->right.data[i] != v) ? 1u : 0u;
      if (!first && p->sequence <= last) ++disorder;
      if (p->left_meta.timestamp_ns != static_cast<std::int64_t>(p->sequence)) ++torn;
      first = false;
      last = p->sequence;
      ++taken;
      q.Done(p);
    }
  });
  std::vector<std::uint8_t> left(static_cast<std::size_t>(w * h)), right(left.size());
  hal::StereoFrame f;
  f.left = ImageView{left.data(), w, h, w};
  f.right = ImageView{right.data(), w, h, w};
  // What a new thread's start allocates (a sanitizer runtime does) is not the queue's.
  while (!running.load()) std::this_thread::yield();
  {
    alloc_guard::NoAllocScope scope;
    for (std::uint64_t i = 0; i < n; ++i) {
      std::memset(left.data(), static_cast<int>(i & 0xFF), left.size());
      std::memset(right.data(), static_cast<int>(i & 0xFF), right.size());
      f.left_meta.timestamp_ns = static_cast<std::int64_t>(i);
      (void)q.Offer(f, nullptr);
    }
    scope.Close();
    CHECK(scope.Allocations() == 0);
  }
  done.store(true);
  q.Wake();
  consumer.join();
  while (RecordedPair* p = q.Take(0)) {
    ++taken;
    q.Done(p);
  }
  const RecordQueueCounters c = q.counters();
  INFO("taken " << taken << ", dropped " << c.dropped_oldest);
  CHECK(torn == 0);
  CHECK(disorder == 0);
  CHECK(c.refused == 0);
  CHECK(taken + c.dropped_oldest == n);
}

TEST_CASE("pair recorder: the folder replays every offered pair bit for bit, with sensor.yaml and trigger rows") {
  const int w = 80, h = 48;
  const std::string dir = test::FreshDir("rec_ok");
  PairRecorder rec;
  REQUIRE_OK(rec.Start(SmallConfig(dir, w, h, 4)));
  const std::vector<test::PairDigest> offered = OfferAll(&rec, 25, w, h);
  REQUIRE_OK(rec.Stop());
  CHECK(rec.end() == RecordEnd::kStopped);
  const PairRecorderStats s = rec.stats();
  CHECK(s.written == 25);
  CHECK(s.dropped_oldest == 0);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  REQUIRE(back.size() == offered.size());
  for (std::size_t i = 0; i < back.size(); ++i) REQUIRE(back[i] == offered[i]);
  CHECK(test::CountRows(dir + "/mav0/trigger0/data.csv") == 25);
  CHECK_FALSE(fs::exists(dir + "/mav0/state_groundtruth_estimate0"));
  const std::string yaml = test::ReadFile(dir + "/mav0/cam1/sensor.yaml");
  CHECK(yaml.find("camera_model: pinhole") != std::string::npos);
  CHECK(yaml.find("distortion_model: radial-tangential") != std::string::npos);
  CHECK(yaml.find("resolution: [80, 48]") != std::string::npos);
  char end[2048];
  rec.FormatEnd(end, sizeof(end));
  CHECK(std::string(end).find("stopped; 25 pairs written") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("pair recorder: GIVEN a write layer that fails WHEN recording THEN the folder replays up to the last complete pair") {
  const int w = 64, h = 40;
  const std::uint64_t n = 12;
  struct Case {
    const char* what;
    FaultyStorage::Op op;
    int fail_at;      // the call (from the first pair on) that fails
    int err;
    std::uint64_t complete;  // pairs the folder must hold
    RecordEnd end;
  };
  // Per pair: WriteFile left, right; SyncDirectory cam0, cam1; Append trigger, cam0, cam1.
  const Case cases[] = {
      {"disk full on a left PNG", FaultyStorage::Op::kWriteFile, 2 * 5, ENOSPC, 5, RecordEnd::kDiskFull},
      {"disk full on a right PNG", FaultyStorage::Op::kWriteFile, 2 * 7 + 1, ENOSPC, 7, RecordEnd::kDiskFull},
      {"I/O error on a directory fsync", FaultyStorage::Op::kSyncDirectory, 2 * 3 + 1, EIO, 3, RecordEnd::kWriteError},
      {"disk full on the trigger row", FaultyStorage::Op::kAppend, 3 * 4, ENOSPC, 4, RecordEnd::kDiskFull},
      {"disk full on cam0's row", FaultyStorage::Op::kAppend, 3 * 6 + 1, ENOSPC, 6, RecordEnd::kDiskFull},
      {"I/O error on cam1's row", FaultyStorage::Op::kAppend, 3 * 2 + 2, EIO, 2, RecordEnd::kWriteError},
  };
  for (const Case& k : cases) {
    DYNAMIC_SECTION(k.what) {
      const std::string dir = test::FreshDir("rec_fault");
      FaultyStorage storage(k.op, k.fail_at, k.err);
      PairRecorder rec;
      REQUIRE_OK(rec.Start(SmallConfig(dir, w, h, 3), &storage));
      storage.Arm();
      const std::vector<test::PairDigest> offered = OfferAll(&rec, n, w, h);
      const Status st = rec.Stop();
      CHECK(storage.injected());
      CHECK_FALSE(st.ok());
      CHECK(rec.end() == k.end);
      const PairRecorderStats s = rec.stats();
      CHECK(s.written == k.complete);
      CHECK(s.written + s.not_recorded + s.dropped_oldest == n);
      char end[2048];
      rec.FormatEnd(end, sizeof(end));
      INFO(end);
      CHECK(std::string(end).find(RecordEndName(k.end)) != std::string::npos);
      CHECK(std::string(end).find(std::strerror(k.err)) != std::string::npos);
      // Both indexes and the trigger log end at the same pair; the replay reads them all.
      CHECK(test::CountRows(dir + "/mav0/cam0/data.csv") == k.complete);
      CHECK(test::CountRows(dir + "/mav0/cam1/data.csv") == k.complete);
      CHECK(test::CountRows(dir + "/mav0/trigger0/data.csv") == k.complete);
      std::size_t files = 0;
      for (const auto& e : fs::directory_iterator(dir + "/mav0/cam0/data")) files += e.is_regular_file() ? 1u : 0u;
      CHECK(files == k.complete);  // the failed pair's image was removed
      std::string error;
      const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
      INFO(error);
      REQUIRE(back.size() == k.complete);
      for (std::size_t i = 0; i < back.size(); ++i) REQUIRE(back[i] == offered[i]);
      fs::remove_all(dir);
    }
  }
}

TEST_CASE("pair recorder: a real full filesystem (a 1 MiB tmpfs) ends the recording with a replayable folder") {
  if (::geteuid() != 0) {
    std::printf("SWBA-SKIP: mounting a tmpfs needs root\n");
    return;
  }
  const std::string dir = test::FreshDir("rec_tmpfs");
  fs::create_directories(dir);
  if (::mount("tmpfs", dir.c_str(), "tmpfs", 0, "size=1m") != 0) {
    std::printf("SWBA-SKIP: cannot mount a tmpfs here (%s)\n", std::strerror(errno));
    fs::remove_all(dir);
    return;
  }
  const int w = 160, h = 120;  // noise compresses badly: ~20 KB per image
  PairRecorder rec;
  PairRecorderConfig c = SmallConfig(dir, w, h, 4);
  c.png = PngCompression::kNone;  // stored: every pair takes 2 x 19 KB
  REQUIRE_OK(rec.Start(c));
  const std::vector<test::PairDigest> offered = OfferAll(&rec, 200, w, h);
  (void)rec.Stop();
  CHECK(rec.end() == RecordEnd::kDiskFull);
  const PairRecorderStats s = rec.stats();
  CHECK(s.written > 5);
  CHECK(s.written < 200);
  std::string error;
  const std::vector<test::PairDigest> back = test::ReplayDigests(dir, &error);
  INFO(error);
  REQUIRE(back.size() == s.written);
  for (std::size_t i = 0; i < back.size(); ++i) REQUIRE(back[i] == offered[i]);
  ::umount(dir.c_str());
  fs::remove_all(dir);
}
