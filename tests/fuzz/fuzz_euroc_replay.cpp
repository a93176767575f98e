// Fuzz target: the EuRoC reader of drivers/replay (DatasetReplay::Open with kEuroc, then a
// full stream through WaitPair). Input, five sections separated by "@@@" lines:
//   mav0/cam0/data.csv, mav0/cam1/data.csv, mav0/cam0/sensor.yaml, mav0/cam1/sensor.yaml,
//   a TUM ground-truth file (empty: none).
// The fixture folder (per process, in /tmp) holds images a.png, b.png (16 x 8 grey),
// wide.png (8 x 8) and bad.png (not a PNG) on both sides; the CSVs may name them.
// Invariants: every index row is accounted for (rows = missing + paired + unpaired, per side);
// pairs are fewer than either side's rows; a stream delivers exactly the pairs Open
// announced, minus the ones refused as undecodable, in increasing left stamps, left/right
// within the pairing tolerance, images of the configured size; ground-truth look-ups answer
// within their tolerance.
#include <sys/stat.h>

#include <cstdlib>
#include <memory>

#include "drivers/replay/dataset_replay.hpp"
#include "fuzz_png_fixture.hpp"
#include "fuzz_util.hpp"

namespace {

using swba::fuzz::WriteFile;

std::string Fixture() {
  const std::string root = swba::fuzz::TempPath("euroc");
  for (const char* d : {"", "/mav0", "/mav0/cam0", "/mav0/cam1", "/mav0/cam0/data", "/mav0/cam1/data"}) {
    (void)::mkdir((root + d).c_str(), 0755);
  }
  const std::string good(reinterpret_cast<const char*>(swba::fuzz::kPng16x8), sizeof(swba::fuzz::kPng16x8));
  const std::string wide(reinterpret_cast<const char*>(swba::fuzz::kPng8x8), sizeof(swba::fuzz::kPng8x8));
  for (const char* cam : {"/mav0/cam0/data/", "/mav0/cam1/data/"}) {
    WriteFile(root + cam + "a.png", good);
    WriteFile(root + cam + "b.png", good);
    WriteFile(root + cam + "wide.png", wide);
    WriteFile(root + cam + "bad.png", "not a png\n");
  }
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string root = Fixture();
  static const std::string gt_path = swba::fuzz::TempPath("euroc_groundtruth.txt");
  const std::vector<std::string> f = swba::fuzz::SplitSections(data, size, 5);
  WriteFile(root + "/mav0/cam0/data.csv", f[0]);
  WriteFile(root + "/mav0/cam1/data.csv", f[1]);
  WriteFile(root + "/mav0/cam0/sensor.yaml", f[2]);
  WriteFile(root + "/mav0/cam1/sensor.yaml", f[3]);
  WriteFile(gt_path, f[4]);

  swba::drivers::ReplayConfig config;
  config.kind = swba::drivers::DatasetKind::kEuroc;
  config.root = root.c_str();
  config.ground_truth_path = f[4].empty() ? nullptr : gt_path.c_str();
  config.buffers_per_side = 2;
  const std::unique_ptr<swba::drivers::DatasetReplay> replay = std::make_unique<swba::drivers::DatasetReplay>(config);

  const swba::Status s = replay->Open();
  if (!s.ok()) {
    swba::fuzz::Note("refused: %s: %s (line %d)", s.key() != nullptr ? s.key() : "", s.message(), s.line());
    FUZZ_CHECK(s.message()[0] != '\0', "refused without a message");
    return 0;
  }
  const swba::drivers::ReplayStats& st = replay->replay_stats();
  const std::size_t pairs = replay->pair_count();
  FUZZ_CHECK(pairs > 0 && st.pairs_available == pairs, "pairs %zu, available %llu", pairs,
             static_cast<unsigned long long>(st.pairs_available));
  FUZZ_CHECK(st.rows_left == st.missing_left + pairs + st.unpaired_left, "left rows not accounted for");
  FUZZ_CHECK(st.rows_right == st.missing_right + pairs + st.unpaired_right, "right rows not accounted for");
  FUZZ_CHECK(pairs <= st.rows_left && pairs <= st.rows_right, "more pairs than rows");
  FUZZ_CHECK(replay->warnings().size() <= swba::drivers::DatasetReplay::kMaxWarnings, "warnings");
  FUZZ_CHECK(replay->calibration().width > 0 && replay->calibration().height > 0, "size of the first image");
  FUZZ_CHECK(replay->ground_truth_count() <= swba::drivers::DatasetReplay::kMaxGroundTruth, "ground truth");

  const swba::hal::CameraConfig native = replay->NativeConfig();
  if (!replay->Configure(native).ok() || !replay->Start().ok()) return 0;
  std::int64_t previous_left = 0;
  std::size_t delivered = 0, refused = 0;
  bool ended = false;
  for (std::size_t k = 0; k <= pairs + 1 && !ended; ++k) {
    swba::hal::StereoFrame frame;
    const swba::Status w = replay->WaitPair(0, &frame);
    if (w.code() == swba::StatusCode::kOutOfRange) {
      ended = true;
      break;
    }
    if (!w.ok()) {
      FUZZ_CHECK(w.code() == swba::StatusCode::kDataLoss || w.code() == swba::StatusCode::kInvalidArgument ||
                     w.code() == swba::StatusCode::kNotSupported || w.code() == swba::StatusCode::kParseError ||
                     w.code() == swba::StatusCode::kCapacityExceeded || w.code() == swba::StatusCode::kNotFound,
                 "unexpected WaitPair status %s", w.message());
      ++refused;
      continue;
    }
    FUZZ_CHECK(frame.left.width == native.width && frame.left.height == native.height &&
                   frame.right.width == native.width && frame.right.height == native.height,
               "image size");
    FUZZ_CHECK(swba::fuzz::Within(frame.left_meta.timestamp_ns, frame.right_meta.timestamp_ns,
                                  config.pair_tolerance_ns),
               "pair %lld / %lld ns", static_cast<long long>(frame.left_meta.timestamp_ns),
               static_cast<long long>(frame.right_meta.timestamp_ns));
    FUZZ_CHECK(delivered == 0 || frame.left_meta.timestamp_ns > previous_left, "left stamps do not increase");
    previous_left = frame.left_meta.timestamp_ns;
    swba::drivers::GroundTruthPose g;
    if (replay->GroundTruthAt(frame.left_meta.timestamp_ns, 5000000, &g).ok()) {
      FUZZ_CHECK(swba::fuzz::Within(g.timestamp_ns, frame.left_meta.timestamp_ns, 5000000),
                 "ground truth at %lld for a pair at %lld", static_cast<long long>(g.timestamp_ns),
                 static_cast<long long>(frame.left_meta.timestamp_ns));
    }
    FUZZ_CHECK(replay->Release(frame).ok(), "release");
    ++delivered;
  }
  swba::fuzz::Note("opened: %zu pairs, %zu delivered, %zu refused, %zu ground-truth poses", pairs, delivered,
                   refused, replay->ground_truth_count());
  FUZZ_CHECK(ended, "the stream did not end after %zu pairs", pairs);
  FUZZ_CHECK(delivered + refused == pairs, "delivered %zu + refused %zu != %zu pairs", delivered, refused, pairs);
  return 0;
}
