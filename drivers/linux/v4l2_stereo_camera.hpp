// V4l2StereoCamera: two V4L2 capture devices, optionally triggered, paired by PairSync.
//
// Each dequeued V4L2 buffer is converted (pixel_convert.hpp: grey, packed, YUYV, Bayer) into a
// driver-owned 8-bit slot and queued back to the device at once, so the kernel never runs
// dry while the application holds frames. Frames go to the pair sync with the driver's
// sequence (gaps = dropped frames) and timestamp; pulses come from the TriggerOutput's ring.
// A device that vanishes (ENODEV) is reported (kDeviceLost), closed, and reopened on later
// WaitPair calls with an exponential backoff; streaming resumes with the same format.
// Buffers flagged V4L2_BUF_FLAG_ERROR or without a CLOCK_MONOTONIC stamp are queued back
// and counted, never paired (the trigger pulses are CLOCK_MONOTONIC). EIO from DQBUF (a
// queue in error: every DQBUF/QBUF fails until STREAMOFF, and a buffer may be lost with it)
// restarts both streams in place — STREAMOFF, then STREAMON with every buffer queued — and
// resets the sync; only when that fails is the device treated as lost.
#pragma once

#include <cstdint>

#include "common/status.hpp"
#include "drivers/linux/v4l2_controls.hpp"
#include "drivers/linux/v4l2_device.hpp"
#include "drivers/support/frame_pool.hpp"
#include "drivers/sync/pair_sync.hpp"
#include "hal/clock.hpp"
#include "hal/stereo_camera.hpp"
#include "hal/trigger_output.hpp"

namespace swba::drivers {

struct V4l2StereoConfig {
  const char* left_path = "/dev/video0";
  const char* right_path = "/dev/video1";
  int v4l2_buffers = 4;       // mmap buffers per device
  int buffers_per_side = 6;   // converted 8-bit slots per side
  // External-trigger mode is a vendor control on most sensors: its id and values come
  // from the board config (0 = no such control: the mode is set by wiring only).
  std::uint32_t trigger_control_id = 0;
  std::int32_t trigger_control_external = 1;
  std::int32_t trigger_control_free_running = 0;
  // Window for end-of-frame stamps (exposure + readout after the pulse), grace and
  // free-running tolerance; kSyncFromRate fields are derived from the configured fps at
  // Configure (ResolveSyncForRate: window [0.1, 0.9] of the period, grace 0.8, tolerance 0.4).
  PairSyncConfig sync{hal::TriggerMode::kExternal, kSyncFromRate, kSyncFromRate, kSyncFromRate, kSyncFromRate};
  // Triggered: both images of a pair are stamped pulse + this (the sensor's trigger delay
  // plus half its exposure: mid-exposure), marks kMidExposure (drivers/support/deliver_pair.hpp);
  // negative keeps the V4L2 end-of-frame stamps. Free-running pairs keep theirs. [ns]
  std::int64_t trigger_stamp_offset_ns = 0;
  // Exposure and gain (drivers/linux/v4l2_controls.hpp), set at every SetUp (Configure and
  // after a reopen) on each side's control path, or on its video node when that is null/empty
  // (a sensor subdev, /dev/v4l-subdevN, on SoC camera pipelines).
  ControlSetting exposure;
  ControlSetting gain;
  const char* left_control_path = nullptr;
  const char* right_control_path = nullptr;
  std::int64_t reopen_backoff_initial_ns = 100000000;  // [ns]
  std::int64_t reopen_backoff_max_ns = 2000000000;     // [ns]
};

// Every dequeued buffer is in exactly one of: offered to the pair sync (sync.left/right.frames),
// error_buffers, non_monotonic_stamps, conversion_errors, CameraStats::no_buffer_drops.
struct V4l2Stats {
  std::uint64_t buffers_dequeued = 0;      // DQBUF successes, both sides
  std::uint64_t non_monotonic_stamps = 0;  // no V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC: requeued, never paired
  std::uint64_t error_buffers = 0;         // V4L2_BUF_FLAG_ERROR (data may be corrupt): requeued, never paired
  std::uint64_t conversion_errors = 0;     // too short for its format: requeued, never paired
  std::uint64_t stream_restarts = 0;       // EIO (a queue in error): both streams restarted in place
  std::uint64_t interrupted_polls = 0;     // EINTR
  std::uint64_t reopen_attempts = 0;
  bool frame_rate_set = false;             // S_PARM accepted (else the device's own rate)
};

class V4l2StereoCamera final : public hal::StereoCamera {
 public:
  // EIO restarts in a row without a frame in between before the device counts as lost.
  static constexpr int kMaxRestartsWithoutFrame = 3;

  // trigger may be null (free-running, or a trigger the application drains itself);
  // clock is used for deadlines and the reopen backoff.
  V4l2StereoCamera(const V4l2StereoConfig& config, const hal::Clock* clock, hal::TriggerOutput* trigger) noexcept
      : config_(config), clock_(clock), trigger_(trigger) {}

  Status Open() noexcept override;
  Status Configure(const hal::CameraConfig& config) noexcept override;
  Status Start() noexcept override;
  Status Stop() noexcept override;
  void Close() noexcept override;
  Status WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept override;
  Status Release(const hal::StereoFrame& frame) noexcept override;
  hal::CameraStats Stats() const noexcept override;
  hal::CameraConfig Config() const noexcept override { return camera_config_; }
  const V4l2Stats& v4l2_stats() const noexcept { return v4l2_stats_; }
  // The sync settings in force (after Configure, with the derived fields filled in).
  const PairSyncConfig& sync_config() const noexcept { return sync_.config(); }

 private:
  static void OnRelease(void* context, Side side, std::uint32_t buffer) noexcept;
  Status SetUp(int side) noexcept;  // format, rate, control, buffers (device already open)
  Status Drain(int side) noexcept;
  void FlushSync() noexcept;
  Status RestartStreams() noexcept;
  void Lose(int side) noexcept;
  void TryReopen() noexcept;
  bool TakePair(hal::StereoFrame* out) noexcept;

  V4l2StereoConfig config_;
  const hal::Clock* clock_;
  hal::TriggerOutput* trigger_;
  V4l2Device device_[2];
  FramePool pool_;
  PairSync sync_;
  hal::CameraConfig camera_config_;
  hal::CameraStats stats_;
  V4l2Stats v4l2_stats_;
  hal::ImageMeta meta_[2][FramePool::kMaxSlotsPerSide] = {};
  std::uint64_t pair_index_ = 0;
  bool opened_ = false;
  bool configured_ = false;
  bool streaming_ = false;
  bool lost_ = false;
  int restarts_without_frame_ = 0;  // stream restarts since the last frame reached the sync
  std::int64_t backoff_ns_ = 0;
  std::int64_t next_reopen_ns_ = 0;
};

}  // namespace swba::drivers
