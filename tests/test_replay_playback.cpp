// Playback of a recording in another order (drivers/replay/playback.hpp): the closed-form
// index mapping, the synthesised stamps and the gain table on their own, then through
// DatasetReplay on the real KITTI and EuRoC folders (frame counts, order, stamps strictly
// increasing, ground truth following the recorded pair, gain applied to the pixels).
#include <algorithm>
#include <cstdint>
#include <cmath>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "drivers/replay/dataset_replay.hpp"
#include "drivers/replay/playback.hpp"
#include "replay_csv.hpp"
#include "test_support.hpp"

using namespace swba::drivers;
using swba::StatusCode;
using swba::hal::StereoFrame;

namespace {

std::string Euroc() { return swba::test::DataDir() + "/euroc_v101_micro"; }
std::string Kitti() { return swba::test::DataDir() + "/kitti_seq1"; }

PlaybackConfig Playback(std::uint32_t stride, std::uint32_t start, PlaybackOrder order, double gain = 1.0) {
  PlaybackConfig p;
  p.stride = stride;
  p.start = start;
  p.order = order;
  p.gain = gain;
  return p;
}

std::vector<std::size_t> Sources(const PlaybackConfig& p, std::size_t pairs) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < PlaybackLength(p, pairs); ++k) out.push_back(PlaybackSource(p, pairs, k));
  return out;
}

struct Played {
  std::vector<std::uint64_t> sequence;  // recorded row of each played frame
  std::vector<std::int64_t> stamp, recorded;
};

// Plays everything, checking that stamps strictly increase and every frame has ground truth.
Played PlayAll(DatasetReplay& replay) {
  REQUIRE_OK(replay.Open());
  REQUIRE_OK(replay.Configure(replay.NativeConfig()));
  REQUIRE_OK(replay.Start());
  Played out;
  StereoFrame f;
  while (replay.WaitPair(0, &f).ok()) {
    out.sequence.push_back(f.left_meta.sequence);
    out.stamp.push_back(f.left_meta.timestamp_ns);
    out.recorded.push_back(replay.RecordedStamp(f));
    CHECK(f.right_meta.timestamp_ns == f.left_meta.timestamp_ns);
    if (out.stamp.size() > 1) CHECK(out.stamp.back() > out.stamp[out.stamp.size() - 2]);
    REQUIRE_OK(replay.Release(f));
  }
  CHECK(out.sequence.size() == replay.played_count());
  return out;
}

using swba::test::CsvStamps;

}  // namespace

TEST_CASE("playback: stride, start, reverse and palindrome map positions to recorded pairs") {
  using O = PlaybackOrder;
  CHECK(Sources(Playback(1, 0, O::kForward), 5) == std::vector<std::size_t>{0, 1, 2, 3, 4});
  CHECK(Sources(Playback(2, 0, O::kForward), 10) == std::vector<std::size_t>{0, 2, 4, 6, 8});
  CHECK(Sources(Playback(3, 0, O::kForward), 10) == std::vector<std::size_t>{0, 3, 6, 9});
  CHECK(Sources(Playback(1, 7, O::kForward), 10) == std::vector<std::size_t>{7, 8, 9});
  CHECK(Sources(Playback(1, 0, O::kReverse), 4) == std::vector<std::size_t>{3, 2, 1, 0});
  // Start and stride select from the recording, then the order applies.
  CHECK(Sources(Playback(2, 3, O::kReverse), 10) == std::vector<std::size_t>{9, 7, 5, 3});
  CHECK(Sources(Playback(2, 4, O::kReverse), 10) == std::vector<std::size_t>{8, 6, 4});
  // Palindrome: forward and back, the turning pair once: 2m - 1 frames.
  CHECK(Sources(Playback(1, 0, O::kPalindrome), 4) == std::vector<std::size_t>{0, 1, 2, 3, 2, 1, 0});
  CHECK(Sources(Playback(3, 1, O::kPalindrome), 10) == std::vector<std::size_t>{1, 4, 7, 4, 1});
  CHECK(Sources(Playback(1, 0, O::kPalindrome), 1) == std::vector<std::size_t>{0});
  // Frame counts of the real clips.
  CHECK(PlaybackLength(Playback(2, 0, O::kForward), 51) == 26);
  CHECK(PlaybackLength(Playback(3, 0, O::kForward), 51) == 17);
  CHECK(PlaybackLength(Playback(1, 20, O::kForward), 51) == 31);
  CHECK(PlaybackLength(Playback(1, 0, O::kPalindrome), 51) == 101);
  CHECK(PlaybackLength(Playback(2, 10, O::kReverse), 51) == 21);
  CHECK(PlaybackLength(Playback(1, 0, O::kPalindrome), 95) == 189);
  // Nothing selected.
  CHECK(PlaybackLength(Playback(1, 51, O::kForward), 51) == 0);
  CHECK(PlaybackLength(Playback(1, 51, O::kPalindrome), 51) == 0);
  CHECK(PlaybackLength(Playback(1, 0, O::kForward), 0) == 0);
}

TEST_CASE("playback: synthesised stamps step by stride x interval and are checked against overflow") {
  const PlaybackConfig p = Playback(3, 0, PlaybackOrder::kReverse);
  CHECK(PlaybackSynthesisesStamps(p));
  CHECK_FALSE(PlaybackSynthesisesStamps(Playback(3, 5, PlaybackOrder::kForward)));
  CHECK(PlaybackStamp(p, 1000, 100000000, 0) == 1000);
  CHECK(PlaybackStamp(p, 1000, 100000000, 4) == 1000 + 4 * 300000000LL);
  const std::int64_t max = swba::hal::kMaxTimestampNs;
  CHECK(PlaybackStampsFit(p, 1403715273262142976LL, 50000000, 189, max));
  CHECK_FALSE(PlaybackStampsFit(p, max - 1000, 50000000, 3, max));
  CHECK_FALSE(PlaybackStampsFit(p, 0, 0, 3, max));                         // no interval
  CHECK_FALSE(PlaybackStampsFit(Playback(1000, 0, PlaybackOrder::kPalindrome), 0, max / 4, 131071, max));
  CHECK(PlaybackStampsFit(p, max - 1, 50000000, 1, max));                  // one frame: nothing added
}

TEST_CASE("playback: the gain table rounds and saturates at 255, the ranges are checked") {
  std::uint8_t t[256];
  BuildGainTable(1.0, t);
  for (int v = 0; v < 256; ++v) CHECK(t[v] == v);
  BuildGainTable(1.5, t);
  CHECK(t[0] == 0);
  CHECK(t[1] == 2);    // 1.5 rounds up
  CHECK(t[100] == 150);
  CHECK(t[170] == 255);
  CHECK(t[171] == 255);  // 256.5: saturated
  CHECK(t[255] == 255);
  BuildGainTable(0.5, t);
  CHECK(t[1] == 1);    // 0.5 rounds up
  CHECK(t[101] == 51);
  CHECK(t[255] == 128);
  for (int v = 1; v < 256; ++v) CHECK(t[v] >= t[v - 1]);

  CHECK(ValidatePlayback(PlaybackConfig{}).ok());
  CHECK(PlaybackConfig{}.identity());
  const auto code_and_key = [](const PlaybackConfig& p) {
    const swba::Status s = ValidatePlayback(p);
    return std::string(swba::StatusCodeName(s.code())) + " " + (s.key() != nullptr ? s.key() : "");
  };
  CHECK(code_and_key(Playback(0, 0, PlaybackOrder::kForward)) == "out of range playback.stride");
  CHECK(code_and_key(Playback(1001, 0, PlaybackOrder::kForward)) == "out of range playback.stride");
  CHECK(code_and_key(Playback(1, 1000001, PlaybackOrder::kForward)) == "out of range playback.start");
  CHECK(code_and_key(Playback(1, 0, PlaybackOrder::kForward, 0.05)) == "out of range playback.gain");
  CHECK(code_and_key(Playback(1, 0, PlaybackOrder::kForward, 10.5)) == "out of range playback.gain");
  CHECK(code_and_key(Playback(1, 0, PlaybackOrder::kForward, std::nan(""))) == "out of range playback.gain");
  CHECK(ValidatePlayback(Playback(1000, 1000000, PlaybackOrder::kPalindrome, 10.0)).ok());
  CHECK(ValidatePlayback(Playback(1, 0, PlaybackOrder::kReverse, 0.1)).ok());
}

TEST_CASE("playback: KITTI with stride 3 from pair 5, reversed: order, stamps, ground truth") {
  SWBA_REQUIRE_DATA(Kitti());
  const std::string root = Kitti();
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  c.root = root.c_str();
  c.playback = Playback(3, 5, PlaybackOrder::kReverse);
  DatasetReplay replay(c);
  const Played p = PlayAll(replay);
  REQUIRE(p.sequence.size() == 16);  // 5, 8, ..., 50
  CHECK(replay.pair_count() == 51);
  CHECK(replay.frame_interval_ns() == 100000000);
  for (std::size_t k = 0; k < p.sequence.size(); ++k) {
    CHECK(p.sequence[k] == 50 - 3 * k);
    CHECK(p.stamp[k] == 500000000LL + static_cast<std::int64_t>(k) * 300000000LL);  // t(s_0) + k * 3 * 100 ms
    CHECK(p.recorded[k] == static_cast<std::int64_t>(p.sequence[k]) * 100000000LL);
    // The ground truth of the played frame is the pose of its recorded pair.
    GroundTruthPose g;
    REQUIRE_OK(replay.GroundTruthAt(p.recorded[k], 0, &g));
    CHECK(g.position_m[2] == replay.ground_truth()[p.sequence[k]].position_m[2]);
  }
}

TEST_CASE("playback: KITTI palindrome mirrors frames and ground truth, stride keeps the recorded stamps") {
  SWBA_REQUIRE_DATA(Kitti());
  const std::string root = Kitti();
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  c.root = root.c_str();
  c.playback = Playback(5, 10, PlaybackOrder::kPalindrome);
  DatasetReplay pal(c);
  const Played p = PlayAll(pal);
  REQUIRE(p.sequence.size() == 17);  // 10, 15, ..., 50, 45, ..., 10
  CHECK(p.sequence[8] == 50);        // the turning pair, once
  CHECK(p.sequence[7] == 45);
  CHECK(p.sequence[9] == 45);
  for (std::size_t k = 0; k < 17; ++k) {
    CHECK(p.sequence[k] == p.sequence[16 - k]);
    CHECK(p.recorded[k] == p.recorded[16 - k]);
    CHECK(p.stamp[k] == 1000000000LL + static_cast<std::int64_t>(k) * 500000000LL);
  }
  c.playback = Playback(2, 0, PlaybackOrder::kForward);
  DatasetReplay fwd(c);
  const Played f = PlayAll(fwd);
  REQUIRE(f.sequence.size() == 26);
  for (std::size_t k = 0; k < 26; ++k) {
    CHECK(f.sequence[k] == 2 * k);
    CHECK(f.stamp[k] == f.recorded[k]);  // forward: the recorded stamps, their real spacing
    CHECK(f.stamp[k] == static_cast<std::int64_t>(2 * k) * 100000000LL);
  }
}

TEST_CASE("playback: EuRoC keeps csv stamps forward and synthesises from the median interval reversed") {
  SWBA_REQUIRE_DATA(Euroc());
  const std::string root = Euroc();
  const std::vector<long long> csv = CsvStamps(root + "/mav0/cam0/data.csv");
  REQUIRE(csv.size() == 95);
  std::vector<long long> gaps;
  for (std::size_t i = 1; i < csv.size(); ++i) gaps.push_back(csv[i] - csv[i - 1]);
  std::nth_element(gaps.begin(), gaps.begin() + static_cast<long>((gaps.size() - 1) / 2), gaps.end());
  const long long median = gaps[(gaps.size() - 1) / 2];
  ReplayConfig c;
  c.kind = DatasetKind::kEuroc;
  c.root = root.c_str();
  c.playback = Playback(2, 20, PlaybackOrder::kForward);
  DatasetReplay fwd(c);
  const Played f = PlayAll(fwd);
  REQUIRE(f.sequence.size() == 38);  // 20, 22, ..., 94
  for (std::size_t k = 0; k < f.sequence.size(); ++k) CHECK(f.stamp[k] == csv[20 + 2 * k]);
  CHECK(fwd.frame_interval_ns() == median);
  CHECK(median > 49000000);
  CHECK(median < 51000000);

  c.playback = Playback(2, 20, PlaybackOrder::kReverse);
  DatasetReplay rev(c);
  const Played r = PlayAll(rev);
  REQUIRE(r.sequence.size() == 38);
  for (std::size_t k = 0; k < r.sequence.size(); ++k) {
    CHECK(r.recorded[k] == csv[94 - 2 * k]);
    CHECK(r.stamp[k] == csv[20] + static_cast<long long>(k) * 2 * median);
  }
}

TEST_CASE("playback: the gain scales every pixel of both images, saturating, without allocating") {
  SWBA_REQUIRE_DATA(Kitti());
  const std::string root = Kitti();
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  c.root = root.c_str();
  c.playback = Playback(1, 49, PlaybackOrder::kForward);  // pairs 49, 50
  DatasetReplay plain(c);
  c.playback.gain = 1.5;
  DatasetReplay bright(c);
  std::uint8_t table[256];
  BuildGainTable(1.5, table);
  for (DatasetReplay* r : {&plain, &bright}) {
    REQUIRE_OK(r->Open());
    REQUIRE_OK(r->Configure(r->NativeConfig()));
    REQUIRE_OK(r->Start());
  }
  std::size_t saturated = 0, pixels = 0;
  for (int pair = 0; pair < 2; ++pair) {
    StereoFrame a, b;
    swba::alloc_guard::NoAllocScope scope;
    const swba::Status sa = plain.WaitPair(0, &a);
    const swba::Status sb = bright.WaitPair(0, &b);
    REQUIRE_NO_ALLOCATIONS(scope);
    REQUIRE_OK(sa);
    REQUIRE_OK(sb);
    CHECK(a.left_meta.sequence == b.left_meta.sequence);
    bool same = true;
    for (const auto& [x, y] : {std::make_pair(a.left, b.left), std::make_pair(a.right, b.right)}) {
      for (int row = 0; row < x.height; ++row) {
        for (int col = 0; col < x.width; ++col) {
          same = same && y.At(col, row) == table[x.At(col, row)];
          saturated += y.At(col, row) == 255 ? 1u : 0u;
          ++pixels;
        }
      }
    }
    CHECK(same);
    REQUIRE_OK(plain.Release(a));
    REQUIRE_OK(bright.Release(b));
  }
  CHECK(saturated > 0);  // KITTI's sky passes 170 x 1.5 > 255
  CHECK(saturated < pixels);
}

TEST_CASE("playback: a start beyond the recording or a bad stride fails at Open with the key") {
  SWBA_REQUIRE_DATA(Kitti());
  const std::string root = Kitti();
  ReplayConfig c;
  c.kind = DatasetKind::kKitti;
  c.root = root.c_str();
  c.playback.start = 51;
  DatasetReplay beyond(c);
  swba::Status s = beyond.Open();
  CHECK(s.code() == StatusCode::kOutOfRange);
  CHECK(std::string(s.key()) == "playback.start");
  c.playback.start = 50;  // one pair: valid for the driver
  DatasetReplay last(c);
  REQUIRE_OK(last.Open());
  CHECK(last.played_count() == 1);
  c.playback.start = 0;
  c.playback.stride = 0;
  DatasetReplay zero(c);
  s = zero.Open();
  CHECK(s.code() == StatusCode::kOutOfRange);
  CHECK(std::string(s.key()) == "playback.stride");
}
