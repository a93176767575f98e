// DatasetReplay: a recorded stereo dataset as a hal::StereoCamera.
//
// EuRoC ASL folders (root/mav0/cam0|cam1/data.csv + data/*.png + sensor.yaml) and KITTI
// odometry folders (root/image_0|image_l, image_1|image_r, calib.txt, optional times.txt and
// poses.txt). Open parses the index files, checks that every listed image exists (a missing
// one is reported as a warning with its csv line and skipped, never fatal) and pairs left
// and right rows by timestamp. WaitPair decodes the next pair into driver-owned buffers
// (libspng with an arena: no heap per frame). Ground truth is exposed as plain data.
// ReplayConfig::playback plays a subset of the pairs in another order, with synthesised
// stamps where the order changes, and scales the images' brightness (playback.hpp).
// A frame spool (frame_spool.hpp: pairs already converted to 8-bit grey, as swba_replay
// writes them from a ROS bag) is read the same way, with two pread calls per pair instead
// of two PNG decodes; its calibration comes from the caller's configuration.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/static_vector.hpp"
#include "common/status.hpp"
#include "drivers/replay/playback.hpp"
#include "drivers/replay/png_decoder.hpp"
#include "drivers/support/frame_pool.hpp"
#include "drivers/support/init_buffer.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

enum class DatasetKind : std::uint8_t { kEuroc, kKitti, kSpool };

struct ReplayConfig {
  DatasetKind kind = DatasetKind::kEuroc;
  const char* root = nullptr;               // EuRoC: the folder holding mav0/; KITTI: the sequence;
                                            // spool: the spool file
  const char* ground_truth_path = nullptr;  // EuRoC, spool: TUM text (t tx ty tz qx qy qz qw) or EuRoC csv
                                            // (t_ns,px,py,pz,qw,qx,qy,qz,...) of the body, optional;
                                            // KITTI: default root/poses.txt when present
  bool loop = false;                        // start again at the end (stamps repeat)
  PlaybackConfig playback;                  // stride, start, order, gain (default: as recorded)
  double kitti_rate_hz = 10.0;              // stamps when times.txt is absent [Hz]
  std::int64_t pair_tolerance_ns = 1000000; // EuRoC left/right stamps pair within this [ns]
  int buffers_per_side = 4;
};

// What a ground-truth pose is the pose of.
enum class GroundTruthFrame : std::uint8_t {
  kNone,
  kBody,        // EuRoC, spool: body (IMU) frame to world; the left camera is body * T_BS(cam0)
  kLeftCamera,  // KITTI: left camera to world (first pose = identity)
};

struct GroundTruthPose {
  std::int64_t timestamp_ns = 0;
  double position_m[3] = {0, 0, 0};               // [m]
  double orientation_xyzw[4] = {0, 0, 0, 1};      // unit quaternion, Hamilton, x y z w
};

// Calibration as the dataset states it (EuRoC: pinhole + radtan, NOT rectified;
// KITTI: rectified, baseline = -P1[3] / P1[0]).
struct ReplayCalibration {
  double fx = 0, fy = 0, cx = 0, cy = 0;  // left camera [px]
  double distortion[4] = {0, 0, 0, 0};    // radtan k1 k2 p1 p2 (EuRoC left)
  bool rectified = false;
  double baseline_m = 0.0;                // KITTI only [m]
  double t_bs_left[16] = {};              // EuRoC camera-to-body, row-major 4x4
  double t_bs_right[16] = {};
  double rate_hz = 0.0;                   // [Hz]
  int width = 0, height = 0;              // [px]
};

struct ReplayStats {
  std::uint64_t rows_left = 0, rows_right = 0;        // index rows read (spool: frames in the source)
  std::uint64_t missing_left = 0, missing_right = 0;  // rows whose image file does not exist
                                                      // (spool: frames the source could not deliver)
  std::uint64_t unpaired_left = 0, unpaired_right = 0;  // existing rows with no partner
  std::uint64_t decode_errors = 0;
  std::uint64_t pairs_available = 0;
};

class DatasetReplay final : public hal::StereoCamera {
 public:
  static constexpr std::size_t kMaxFrames = 65536;
  static constexpr std::size_t kMaxGroundTruth = 200000;
  static constexpr std::size_t kMaxWarnings = 32;
  static constexpr std::size_t kMaxPath = 1024;

  explicit DatasetReplay(const ReplayConfig& config) noexcept : config_(config) {}
  ~DatasetReplay() override { CloseSpool(); }

  Status Open() noexcept override;
  Status Configure(const hal::CameraConfig& config) noexcept override;
  Status Start() noexcept override;
  Status Stop() noexcept override;
  void Close() noexcept override;
  // Ignores the timeout (the data is on disk). kOutOfRange at the end (unless looping);
  // kDataLoss for a pair that cannot be decoded (it is skipped: call again).
  Status WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept override;
  Status Release(const hal::StereoFrame& frame) noexcept override;
  hal::CameraStats Stats() const noexcept override;
  hal::CameraConfig Config() const noexcept override { return camera_config_; }

  // The configuration that matches the recording (size, rate): pass it to Configure.
  hal::CameraConfig NativeConfig() const noexcept;
  const ReplayCalibration& calibration() const noexcept { return calibration_; }
  const ReplayStats& replay_stats() const noexcept { return replay_stats_; }
  // Problems found at Open (missing files with their csv line), at most kMaxWarnings.
  const VectorRef<Status>& warnings() const noexcept { return warnings_; }
  // Pairs in the recording, and pairs one pass of the playback delivers.
  std::size_t pair_count() const noexcept { return entry_count_; }
  std::size_t played_count() const noexcept { return played_count_; }
  // The recording's frame interval: the median spacing of consecutive pairs [ns].
  std::int64_t frame_interval_ns() const noexcept { return interval_ns_; }
  // Rewinds to the first played pair.
  void Rewind() noexcept { next_position_ = 0; }
  // The recorded left stamp of a delivered frame (differs from its timestamp where the
  // playback synthesises stamps): the key for the ground truth of that frame.
  std::int64_t RecordedStamp(const hal::StereoFrame& frame) const noexcept;

  GroundTruthFrame ground_truth_frame() const noexcept { return ground_truth_frame_; }
  std::size_t ground_truth_count() const noexcept { return ground_truth_count_; }
  const GroundTruthPose* ground_truth() const noexcept { return ground_truth_.data(); }
  // The ground-truth pose nearest to t_ns within tolerance_ns, else kNotFound.
  Status GroundTruthAt(std::int64_t t_ns, std::int64_t tolerance_ns, GroundTruthPose* out) const noexcept;
  std::size_t png_arena_high_water() const noexcept { return decoder_.arena_high_water(); }

 private:
  struct Entry {
    std::int64_t left_ns, right_ns;
    std::uint64_t left_sequence, right_sequence;  // row index in the index file
    std::uint32_t left_path, right_path;          // offsets into paths_ (spool: image indices)
  };
  Status OpenEuroc() noexcept;
  Status OpenKitti() noexcept;
  Status OpenSpool() noexcept;
  Status ReadSpoolImage(std::uint32_t image, const MutableImageView& out) noexcept;
  void CloseSpool() noexcept;
  Status Finish(std::size_t max_file_bytes) noexcept;
  Status SetUpPlayback() noexcept;
  std::int64_t MedianInterval() const noexcept;
  Status LoadTumGroundTruth(const char* path) noexcept;
  Status LoadKittiPoses(const char* path) noexcept;
  std::uint32_t AddPath(const char* path) noexcept;
  void Warn(const Status& s) noexcept { (void)warnings_.push_back(s); }

  ReplayConfig config_;
  ReplayCalibration calibration_;
  ReplayStats replay_stats_;
  hal::CameraConfig camera_config_;
  hal::CameraStats stats_;
  StaticVector<Status, kMaxWarnings> warnings_;
  InitBuffer<Entry> entries_;
  std::size_t entry_count_ = 0;
  std::size_t played_count_ = 0;
  std::size_t next_position_ = 0;  // playback position of the next WaitPair
  std::int64_t interval_ns_ = 0;
  std::uint8_t gain_table_[256] = {};
  InitBuffer<char> paths_;
  std::size_t paths_used_ = 0;
  InitBuffer<GroundTruthPose> ground_truth_;
  std::size_t ground_truth_count_ = 0;
  GroundTruthFrame ground_truth_frame_ = GroundTruthFrame::kNone;
  PngDecoder decoder_;
  int spool_fd_ = -1;               // kSpool: the open spool file
  FramePool pool_;
  hal::ImageMeta meta_[2][FramePool::kMaxSlotsPerSide] = {};
  std::uint64_t pair_index_ = 0;
  bool opened_ = false;
  bool configured_ = false;
  bool streaming_ = false;
};

}  // namespace swba::drivers
