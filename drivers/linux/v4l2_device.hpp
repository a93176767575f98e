// V4l2Device: one V4L2 capture node, mmap streaming, non-blocking dequeue.
//
// Single-planar (V4L2_BUF_TYPE_VIDEO_CAPTURE) where the node offers it, else multi-planar
// (VIDEO_CAPTURE_MPLANE, as on many SoC camera interfaces) with the one plane every
// supported format has; the rest of the driver sees no difference.
//
// Every errno is translated at this boundary: ENOENT -> kNotFound, ENODEV/ENXIO -> kDeviceLost
// (the device vanished), EAGAIN -> kTimeout (nothing ready), EINTR is retried, the rest
// kIoError with the errno as the Status index (IsEio tells EIO, a queue in error, apart). Buffers are mmap'd once (REQBUFS with a bounded count) and re-queued after
// STREAMOFF, so a restart needs no new mapping.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

struct V4l2Frame {
  int index = -1;                  // V4L2 buffer index (queue it back when done)
  const std::uint8_t* data = nullptr;
  std::size_t bytes_used = 0;
  std::uint64_t sequence = 0;      // the driver's frame counter
  std::int64_t timestamp_ns = 0;   // [ns]
  bool monotonic = false;          // V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC was set
  hal::TimestampMarks marks = hal::TimestampMarks::kUnknown;
  bool error = false;              // V4L2_BUF_FLAG_ERROR: data may be corrupt
};

class V4l2Device {
 public:
  // mmap buffers per device: the one range of V4l2StereoConfig::v4l2_buffers and of the
  // config key linux.v4l2_buffers.
  static constexpr int kMinBuffers = 2;
  static constexpr int kMaxBuffers = 8;

  V4l2Device() = default;
  ~V4l2Device() { Close(); }
  V4l2Device(const V4l2Device&) = delete;
  V4l2Device& operator=(const V4l2Device&) = delete;

  // Opens the node and checks it is a streaming video capture device.
  Status Open(const char* path) noexcept;
  // S_FMT; kNotSupported when the device substitutes another format or size.
  Status SetFormat(hal::PixelFormat format, int width, int height) noexcept;
  // S_PARM frame interval; kNotSupported when the device has no frame-rate control.
  Status SetFrameRate(double fps) noexcept;
  // VIDIOC_S_CTRL, e.g. a sensor's vendor "trigger mode" control.
  Status SetControl(std::uint32_t id, std::int32_t value) noexcept;
  // The id of the control called `name` (VIDIOC_QUERYCTRL enumeration); kNotFound if none.
  Status FindControl(const char* name, std::uint32_t* id) noexcept;
  // VIDIOC_ENUM_FMT lists the fourcc of `format` (on the node's buffer type); false when not
  // open or not listed.
  bool OffersFormat(hal::PixelFormat format) const noexcept;
  Status MapBuffers(int count) noexcept;
  // Unmaps and REQBUFS(0): needed before a new S_FMT.
  Status FreeBuffers() noexcept;
  Status StreamOn() noexcept;
  Status StreamOff() noexcept;
  // Non-blocking DQBUF. kTimeout when nothing is ready.
  Status Dequeue(V4l2Frame* out) noexcept;
  Status Queue(int index) noexcept;
  void Close() noexcept;

  int fd() const noexcept { return fd_; }
  bool is_open() const noexcept { return fd_ >= 0; }
  bool streaming() const noexcept { return streaming_; }
  std::size_t bytes_per_line() const noexcept { return bytes_per_line_; }
  std::size_t image_bytes() const noexcept { return image_bytes_; }
  int buffer_count() const noexcept { return buffer_count_; }
  bool multiplanar() const noexcept { return multiplanar_; }

 private:
  void Unmap() noexcept;
  int fd_ = -1;
  bool streaming_ = false;
  bool multiplanar_ = false;  // VIDEO_CAPTURE_MPLANE: every buffer call carries one v4l2_plane
  std::size_t bytes_per_line_ = 0;
  std::size_t image_bytes_ = 0;
  int buffer_count_ = 0;
  void* map_[kMaxBuffers] = {};
  std::size_t map_length_[kMaxBuffers] = {};
};

// Translates an errno from a V4L2/GPIO call into a Status with a static message.
Status ErrnoStatus(int err, const char* what) noexcept;
// EIO from the streaming ioctls: the queue is in error (vb2_queue_error) or the driver hit
// a transient fault; DQBUF/QBUF fail until STREAMOFF, and a buffer may be lost with it.
bool IsEio(const Status& status) noexcept;
std::uint32_t FourCc(hal::PixelFormat format) noexcept;

}  // namespace swba::drivers
