// EurocWriter: recorded stereo pairs as an EuRoC ASL folder, the layout DatasetReplay reads.
//
//   root/mav0/cam0/sensor.yaml, cam1/sensor.yaml   the calibration (EuRoC's keys and units)
//   root/mav0/cam0/data/<stamp_ns>.png, cam1/...   8-bit grey PNG, named by each image's stamp
//   root/mav0/cam0/data.csv, cam1/data.csv         "#timestamp [ns],filename"
//   root/mav0/trigger0/data.csv                    per pair: trigger stamp and sequence, both
//                                                  image stamps and camera sequence numbers
//   root/mav0/state_groundtruth_estimate0/data.csv per pair, when the rig knows it (sim): the
//                                                  left camera pose (body = left camera)
//
// Order of one pair, so that a folder cut short anywhere (disk full, a write error, power
// loss, SIGINT) replays up to its last complete pair: both PNGs written whole, fsynced and
// closed, their directories fsynced; then the trigger and ground-truth rows; then the two
// data.csv rows. A failed write removes that pair's files and cuts the rows already
// appended back, so the index never lists an image that is not complete on disk. The first
// failure ends the recording (Status with the file's path in failed_path()).
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "drivers/record/png_encoder.hpp"
#include "drivers/record/record_queue.hpp"
#include "drivers/record/record_storage.hpp"

namespace swba::drivers {

// One camera as sensor.yaml states it.
struct EurocCameraInfo {
  double T_BS[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // camera -> body, row-major 4x4
  double rate_hz = 20.0;                                               // [Hz]
  int width = 0, height = 0;                                           // [px]
  double intrinsics[4] = {0, 0, 0, 0};                                 // fu fv cu cv [px]
  double distortion[4] = {0, 0, 0, 0};  // radial-tangential k1 k2 p1 p2, or equidistant k1 k2 k3 k4
  bool equidistant = false;             // distortion_model: equidistant, else radial-tangential
};

struct EurocWriterStats {
  std::uint64_t written = 0;       // complete pairs on disk and in both data.csv
  std::uint64_t out_of_order = 0;  // skipped: a stamp not after the previous pair's (replay needs increasing)
  std::uint64_t png_bytes = 0;     // [bytes] of PNG written
};

class EurocWriter {
 public:
  static constexpr std::size_t kMaxPath = 1024;      // any file of the folder [bytes, NUL included]
  static constexpr std::size_t kMaxRoot = kMaxPath - 96;  // the folder itself: room for mav0/... names

  EurocWriter() noexcept = default;
  ~EurocWriter() { Close(); }
  EurocWriter(const EurocWriter&) = delete;
  EurocWriter& operator=(const EurocWriter&) = delete;

  // Creates the folders, writes both sensor.yaml and the csv headers. `storage` is not owned.
  Status Open(RecordStorage* storage, const char* root, const EurocCameraInfo cameras[2],
              bool with_ground_truth) noexcept;
  // Encodes and writes one pair in the order above. Not ok: the recording must end.
  Status WritePair(const RecordedPair& pair, PngEncoder* encoder) noexcept;
  void Close() noexcept;

  const EurocWriterStats& stats() const noexcept { return stats_; }
  // The file the last failure concerned (empty if none).
  const char* failed_path() const noexcept { return failed_path_; }
  const char* root() const noexcept { return root_; }

 private:
  enum Log { kCam0, kCam1, kTrigger, kGroundTruth, kLogs };
  Status WriteImage(int camera, std::int64_t stamp_ns, const MutableImageView& image, PngEncoder* encoder) noexcept;
  Status AppendRows(const RecordedPair& pair) noexcept;
  Status Fail(const Status& s, const char* path) noexcept;

  RecordStorage* storage_ = nullptr;
  char root_[kMaxRoot] = {};
  char failed_path_[kMaxPath] = {};
  char path_[kMaxPath] = {};
  int logs_[kLogs] = {-1, -1, -1, -1};
  std::size_t log_bytes_[kLogs] = {};
  bool with_ground_truth_ = false;
  bool have_last_ = false;
  std::int64_t last_left_ns_ = 0, last_right_ns_ = 0;
  EurocWriterStats stats_;
};

}  // namespace swba::drivers
