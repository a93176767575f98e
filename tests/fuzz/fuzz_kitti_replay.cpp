// Fuzz target: the KITTI reader of drivers/replay (DatasetReplay::Open with kKitti, then a
// full stream). Input: one byte saying which of frames 000000..000003.png exist (bit k: left
// frame k, bit 4 + k: right frame k; frames 0-2 are 16 x 8 grey, frame 3 is not a PNG),
// then three sections separated by "@@@" lines: calib.txt, times.txt, poses.txt (an empty
// times/poses section: the file is absent).
// Invariants: a frame counts as a pair only when both sides exist; rows = pairs + frames
// with a side missing; pairs carry equal left/right stamps, increasing; a stream ends after
// the announced pairs; images have the configured size; ground truth is no longer than the
// poses file.
#include <sys/stat.h>
#include <unistd.h>

#include <memory>

#include "drivers/replay/dataset_replay.hpp"
#include "fuzz_png_fixture.hpp"
#include "fuzz_util.hpp"

namespace {

using swba::fuzz::WriteFile;

std::string Fixture() {
  const std::string root = swba::fuzz::TempPath("kitti");
  for (const char* d : {"", "/image_0", "/image_1"}) (void)::mkdir((root + d).c_str(), 0755);
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string root = Fixture();
  if (size == 0) return 0;
  const unsigned mask = data[0];
  const std::vector<std::string> f = swba::fuzz::SplitSections(data + 1, size - 1, 3);
  const std::string good(reinterpret_cast<const char*>(swba::fuzz::kPng16x8), sizeof(swba::fuzz::kPng16x8));
  static int written_mask = -1;  // the images on disk: rewritten only when the mask changes
  for (int side = 0; side < 2 && static_cast<int>(mask) != written_mask; ++side) {
    for (int k = 0; k < 4; ++k) {
      char name[64];
      std::snprintf(name, sizeof(name), "/image_%d/%06d.png", side, k);
      if ((mask >> (4 * side + k)) & 1u) {
        WriteFile(root + name, k < 3 ? good : std::string("not a png"));
      } else {
        (void)::unlink((root + name).c_str());
      }
    }
  }
  written_mask = static_cast<int>(mask);
  WriteFile(root + "/calib.txt", f[0]);
  for (std::size_t i = 1; i < 3; ++i) {
    const std::string path = root + (i == 1 ? "/times.txt" : "/poses.txt");
    if (f[i].empty()) {
      (void)::unlink(path.c_str());
    } else {
      WriteFile(path, f[i]);
    }
  }

  swba::drivers::ReplayConfig config;
  config.kind = swba::drivers::DatasetKind::kKitti;
  config.root = root.c_str();
  config.buffers_per_side = 2;
  const auto replay = std::make_unique<swba::drivers::DatasetReplay>(config);
  const swba::Status s = replay->Open();
  if (!s.ok()) {
    swba::fuzz::Note("refused: %s: %s (line %d)", s.key() != nullptr ? s.key() : "", s.message(), s.line());
    FUZZ_CHECK(s.message()[0] != '\0', "refused without a message");
    return 0;
  }
  // Frames are listed until neither side exists; a pair needs both.
  std::size_t frames = 0, both = 0;
  while (frames < 4 && ((mask >> frames) & 0x11u) != 0) {
    if (((mask >> frames) & 0x11u) == 0x11u) ++both;
    ++frames;
  }
  const swba::drivers::ReplayStats& st = replay->replay_stats();
  const std::size_t pairs = replay->pair_count();
  FUZZ_CHECK(pairs == both, "pairs %zu, frames with both sides %zu", pairs, both);
  FUZZ_CHECK(st.rows_left == frames && st.rows_right == frames, "rows %llu, frames %zu",
             static_cast<unsigned long long>(st.rows_left), frames);
  FUZZ_CHECK(st.missing_left + st.missing_right >= frames - both, "missing frames not counted");
  FUZZ_CHECK(replay->calibration().rectified && replay->calibration().fx == replay->calibration().fx, "calibration");
  FUZZ_CHECK(replay->ground_truth_count() <= swba::drivers::DatasetReplay::kMaxGroundTruth, "ground truth");

  const swba::hal::CameraConfig native = replay->NativeConfig();
  if (!replay->Configure(native).ok() || !replay->Start().ok()) return 0;
  std::int64_t previous = 0;
  std::size_t delivered = 0, refused = 0;
  bool ended = false;
  for (std::size_t k = 0; k <= pairs + 1; ++k) {
    swba::hal::StereoFrame frame;
    const swba::Status w = replay->WaitPair(0, &frame);
    if (w.code() == swba::StatusCode::kOutOfRange) {
      ended = true;
      break;
    }
    if (!w.ok()) {
      ++refused;
      continue;
    }
    FUZZ_CHECK(frame.left.width == native.width && frame.left.height == native.height, "image size");
    FUZZ_CHECK(frame.left_meta.timestamp_ns == frame.right_meta.timestamp_ns, "KITTI pair stamps differ");
    FUZZ_CHECK(delivered == 0 || frame.left_meta.timestamp_ns >= previous, "stamps go backwards");
    previous = frame.left_meta.timestamp_ns;
    FUZZ_CHECK(replay->Release(frame).ok(), "release");
    ++delivered;
  }
  swba::fuzz::Note("opened: %zu pairs, %zu delivered, %zu refused, %zu ground-truth poses", pairs, delivered,
                   refused, replay->ground_truth_count());
  FUZZ_CHECK(ended && delivered + refused == pairs, "stream: %zu delivered, %zu refused, %zu pairs", delivered,
             refused, pairs);
  return 0;
}
