// hal::StereoCamera: a synchronised pair of cameras delivering matched stereo frames.
//
// Images live in driver-owned buffers allocated at Configure; WaitPair hands out views
// into them and Release gives them back. Nothing allocates between Start and Stop.
// Lifecycle: Open -> Configure -> Start -> (WaitPair/Release)* -> Stop -> [Start ...] -> Close.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"

namespace swba::hal {

// What the device delivers; every driver hands out 8-bit grey views whatever it negotiated.
enum class PixelFormat : std::uint8_t {
  kGrey8,  // V4L2 GREY (Y8)
  kY10,    // 10-bit in 16-bit little-endian words; shifted down to 8 bits
  kY16,    // 16-bit; the top 8 bits are kept
  kYuyv,   // packed 4:2:2; the Y samples are kept
  kY10p,   // V4L2 Y10P, MIPI RAW10: 4 pixels in 5 bytes; the high 8 bits are kept
  kY12,    // 12-bit in 16-bit little-endian words; shifted down to 8 bits
  kY16Be,  // 16-bit big-endian (V4L2 Y16_BE); the top 8 bits are kept
  kBayerRggb8,  // 8-bit raw Bayer, RGRG../GBGB..; the green plane (drivers/linux/pixel_convert.hpp)
  kBayerBggr8,  // 8-bit raw Bayer, BGBG../GRGR.. (V4L2 BA81)
  kBayerGrbg8,  // 8-bit raw Bayer, GRGR../BGBG..
  kBayerGbrg8,  // 8-bit raw Bayer, GBGB../RGRG..
};
const char* PixelFormatName(PixelFormat format) noexcept;
// Every PixelFormat, in enum order (probe listings, config parsing, the contract suite).
inline constexpr PixelFormat kPixelFormats[] = {
    PixelFormat::kGrey8,      PixelFormat::kY10,        PixelFormat::kY16,        PixelFormat::kYuyv,
    PixelFormat::kY10p,       PixelFormat::kY12,        PixelFormat::kY16Be,      PixelFormat::kBayerRggb8,
    PixelFormat::kBayerBggr8, PixelFormat::kBayerGrbg8, PixelFormat::kBayerGbrg8};
constexpr bool PixelFormatsInEnumOrder() {
  for (std::size_t i = 0; i < sizeof(kPixelFormats) / sizeof(kPixelFormats[0]); ++i) {
    if (static_cast<std::size_t>(kPixelFormats[i]) != i) return false;
  }
  return true;
}
static_assert(PixelFormatsInEnumOrder(), "kPixelFormats lists every PixelFormat in enum order");

enum class TriggerMode : std::uint8_t {
  kExternal,     // both cameras expose on the trigger line; pairs matched to pulses
  kFreeRunning,  // no trigger line; pairs matched by timestamp tolerance
};

// Which instant an image timestamp marks.
enum class TimestampMarks : std::uint8_t {
  kUnknown,
  kStartOfExposure,
  kEndOfFrame,  // V4L2 default: the time the last line was received
  kMidExposure,  // triggered: the pulse's rising edge plus the configured stamp offset
};

struct CameraConfig {
  PixelFormat format = PixelFormat::kGrey8;
  int width = 752;   // [px]
  int height = 480;  // [px]
  double fps = 20.0;  // nominal frame rate [Hz]
  TriggerMode trigger_mode = TriggerMode::kExternal;
};

// Image quality flags set by the driver (a cheap subsampled check).
enum ImageFlags : std::uint32_t {
  kImageOk = 0,
  kImageBlack = 1u << 0,      // mean below the black threshold
  kImageSaturated = 1u << 1,  // mean above the saturation threshold
};

// Largest |timestamp| a driver hands out or the pair sync accepts [ns]: 2^62 - 1 (146 years;
// dataset epochs are ~1.4e18). Below it the difference of any two stamps, and a stamp plus a
// latency window, stay inside int64: a corrupt stamp is refused (and counted), never wrapped.
inline constexpr std::int64_t kMaxTimestampNs = (std::int64_t{1} << 62) - 1;
// Largest latency window, tolerance or grace period the pair sync accepts [ns] (2^60).
inline constexpr std::int64_t kMaxSyncSpanNs = std::int64_t{1} << 60;

struct ImageMeta {
  std::uint64_t sequence = 0;    // per-camera frame counter (driver/sensor); gaps are drops
  std::int64_t timestamp_ns = 0; // CLOCK_MONOTONIC (or the recording's clock) [ns]
  TimestampMarks marks = TimestampMarks::kUnknown;
  std::uint32_t flags = kImageOk;  // ImageFlags
};

struct StereoFrame {
  ImageView left;   // 8-bit grey, driver-owned until Release
  ImageView right;
  ImageMeta left_meta;
  ImageMeta right_meta;
  bool triggered = false;              // matched to a trigger pulse (else: by timestamp)
  std::uint64_t trigger_sequence = 0;  // pulse sequence (triggered) or pair index
  std::int64_t trigger_time_ns = 0;    // pulse issue time [ns] (triggered), else left stamp
  std::uint64_t pair_index = 0;        // pairs delivered since Open, 0-based
  std::uint32_t handle = 0;            // driver's buffer handle; 0 = no frame
};

// Pair sync counters: every frame that does not end up in a pair is in exactly one of them.
struct SideSyncCounters {
  std::uint64_t frames = 0;          // frames offered to the sync
  std::uint64_t unmatched = 0;       // fits no trigger window
  std::uint64_t duplicated = 0;      // same sequence/timestamp again, or a second frame in one window
  std::uint64_t out_of_order = 0;    // sequence or timestamp went backwards, or |stamp| > kMaxTimestampNs
  std::uint64_t late = 0;            // its pulse had already been given up
  std::uint64_t sequence_gaps = 0;   // frames missing by the camera's own sequence numbers
  std::uint64_t queue_overflow = 0;  // dropped (oldest first) because a bounded queue was full
};

struct SyncCounters {
  std::uint64_t pairs = 0;           // pairs produced
  std::uint64_t dropped_left = 0;    // a pulse got a right frame but no left one
  std::uint64_t dropped_right = 0;   // a pulse got a left frame but no right one
  std::uint64_t dropped_both = 0;    // a pulse got no frame at all (missed pulse)
  std::uint64_t trigger_pulses = 0;  // pulses offered
  std::uint64_t trigger_sequence_gaps = 0;  // pulse records missing by sequence
  std::uint64_t trigger_overflow = 0;       // pending pulses given up because the queue was full
  std::uint64_t trigger_rejected = 0;       // pulse records whose sequence went backwards, or |time| > kMaxTimestampNs
  std::uint64_t output_overflow = 0;        // produced pairs dropped (oldest) before being read
  std::uint64_t flushed_frames = 0;         // frames released by a Reset (stop, device lost)
  SideSyncCounters left;
  SideSyncCounters right;
};

struct CameraStats {
  SyncCounters sync;
  std::uint64_t pairs_delivered = 0;
  std::uint64_t timeouts = 0;
  std::uint64_t no_buffer_drops = 0;   // a frame arrived while every buffer was held
  std::uint64_t black_frames = 0;
  std::uint64_t saturated_frames = 0;
  std::uint64_t device_lost = 0;       // ENODEV-like events
  std::uint64_t device_recovered = 0;
  std::uint64_t release_errors = 0;    // Release of an unknown or stale frame
  std::uint64_t io_errors = 0;
  std::uint64_t data_errors = 0;       // missing/corrupt recorded files (replay)
};

class StereoCamera {
 public:
  virtual ~StereoCamera() = default;
  virtual Status Open() noexcept = 0;
  // Negotiates the format and allocates every buffer. kNotSupported for a format or size
  // the implementation cannot deliver.
  virtual Status Configure(const CameraConfig& config) noexcept = 0;
  virtual Status Start() noexcept = 0;
  // Stops streaming; frames not yet released become stale (Release refuses them).
  virtual Status Stop() noexcept = 0;
  virtual void Close() noexcept = 0;
  // Waits up to timeout_ns [ns] (the implementation's clock) for the next matched pair.
  // kTimeout: none arrived; kDeviceLost: a camera vanished (recovery is attempted on the
  // following calls); kOutOfRange: a recording ended; kFailedPrecondition: not started.
  virtual Status WaitPair(std::int64_t timeout_ns, StereoFrame* out) noexcept = 0;
  // Returns the frame's buffers. kNotFound for an unknown, stale or already released frame.
  virtual Status Release(const StereoFrame& frame) noexcept = 0;
  virtual CameraStats Stats() const noexcept = 0;
  // The configuration in force (after Configure).
  virtual CameraConfig Config() const noexcept = 0;
};

inline const char* PixelFormatName(PixelFormat format) noexcept {
  switch (format) {
    case PixelFormat::kGrey8: return "GREY";
    case PixelFormat::kY10: return "Y10";
    case PixelFormat::kY16: return "Y16";
    case PixelFormat::kYuyv: return "YUYV";
    case PixelFormat::kY10p: return "Y10P";
    case PixelFormat::kY12: return "Y12";
    case PixelFormat::kY16Be: return "Y16_BE";
    case PixelFormat::kBayerRggb8: return "SRGGB8";
    case PixelFormat::kBayerBggr8: return "SBGGR8";
    case PixelFormat::kBayerGrbg8: return "SGRBG8";
    case PixelFormat::kBayerGbrg8: return "SGBRG8";
  }
  return "unknown";
}

}  // namespace swba::hal
