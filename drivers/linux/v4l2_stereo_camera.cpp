#include "drivers/linux/v4l2_stereo_camera.hpp"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include "drivers/linux/pixel_convert.hpp"
#include "drivers/support/deliver_pair.hpp"
#include "drivers/support/image_check.hpp"

namespace swba::drivers {

void V4l2StereoCamera::OnRelease(void* context, Side side, std::uint32_t buffer) noexcept {
  static_cast<V4l2StereoCamera*>(context)->pool_.Free(side == Side::kLeft ? 0 : 1, static_cast<int>(buffer));
}

Status V4l2StereoCamera::Open() noexcept {
  if (clock_ == nullptr) return Status(StatusCode::kInvalidArgument, "a clock is required", "clock");
  const char* paths[2] = {config_.left_path, config_.right_path};
  for (int s = 0; s < 2; ++s) {
    const Status st = device_[s].Open(paths[s]);
    if (!st.ok()) {
      device_[0].Close();
      return st.WithKey(s == 0 ? "left_path" : "right_path");
    }
  }
  opened_ = true;
  return Status::Ok();
}

Status V4l2StereoCamera::SetUp(int side) noexcept {
  V4l2Device& d = device_[side];
  SWBA_RETURN_IF_ERROR(d.SetFormat(camera_config_.format, camera_config_.width, camera_config_.height));
  v4l2_stats_.frame_rate_set = d.SetFrameRate(camera_config_.fps).ok();
  if (config_.trigger_control_id != 0) {
    const std::int32_t value = camera_config_.trigger_mode == hal::TriggerMode::kExternal
                                   ? config_.trigger_control_external
                                   : config_.trigger_control_free_running;
    SWBA_RETURN_IF_ERROR(d.SetControl(config_.trigger_control_id, value));
  }
  if (config_.exposure.mode != ControlSetting::Mode::kKeep || config_.gain.mode != ControlSetting::Mode::kKeep) {
    const char* path = side == 0 ? config_.left_control_path : config_.right_control_path;
    if (path == nullptr || path[0] == '\0') {
      SWBA_RETURN_IF_ERROR(ApplyExposureGain(d.fd(), config_.exposure, config_.gain));
    } else {
      int fd;
      do {
        fd = ::open(path, O_RDWR | O_CLOEXEC);
      } while (fd < 0 && errno == EINTR);
      if (fd < 0) return ErrnoStatus(errno, "open").WithKey(side == 0 ? "left_control_path" : "right_control_path");
      const Status st = ApplyExposureGain(fd, config_.exposure, config_.gain);
      ::close(fd);
      SWBA_RETURN_IF_ERROR(st);
    }
  }
  return d.MapBuffers(config_.v4l2_buffers);
}

Status V4l2StereoCamera::Configure(const hal::CameraConfig& config) noexcept {
  if (!opened_) return Status(StatusCode::kFailedPrecondition, "configure before open");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "configure while streaming");
  if (!(config.fps > 0.0)) return Status(StatusCode::kInvalidArgument, "fps must be positive", "fps");
  PairSyncConfig sync = config_.sync;
  sync.mode = config.trigger_mode;
  SWBA_RETURN_IF_ERROR(ResolveSyncForRate(config.fps, &sync));
  camera_config_ = config;
  for (int s = 0; s < 2; ++s) {
    const Status st = SetUp(s);
    if (!st.ok()) {
      configured_ = false;
      return st;
    }
  }
  SWBA_RETURN_IF_ERROR(sync_.Configure(sync, &OnRelease, this));
  SWBA_RETURN_IF_ERROR(pool_.Allocate(config_.buffers_per_side, config.width, config.height));
  configured_ = true;
  return Status::Ok();
}

Status V4l2StereoCamera::Start() noexcept {
  if (!configured_) return Status(StatusCode::kFailedPrecondition, "start before configure");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "already streaming");
  for (int s = 0; s < 2; ++s) {
    const Status st = device_[s].StreamOn();
    if (!st.ok()) {
      if (s == 1) (void)device_[0].StreamOff();
      return st;
    }
  }
  sync_.Reset();
  restarts_without_frame_ = 0;
  streaming_ = true;
  return Status::Ok();
}

Status V4l2StereoCamera::Stop() noexcept {
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "not streaming");
  streaming_ = false;
  Status result = Status::Ok();
  for (int s = 0; s < 2; ++s) {
    if (device_[s].streaming()) {
      const Status st = device_[s].StreamOff();
      if (!st.ok()) result = st;
    }
  }
  sync_.Reset();
  pool_.FreeAll();
  return result;
}

void V4l2StereoCamera::Close() noexcept {
  if (streaming_) (void)Stop();
  device_[0].Close();
  device_[1].Close();
  opened_ = configured_ = false;
}

void V4l2StereoCamera::FlushSync() noexcept {
  sync_.Reset();
  for (int s = 0; s < 2; ++s) {
    for (int i = 0; i < pool_.slots(); ++i) {
      if (pool_.GetState(s, i) != FramePool::State::kHeld) pool_.Free(s, i);
    }
  }
}

Status V4l2StereoCamera::RestartStreams() noexcept {
  ++v4l2_stats_.stream_restarts;
  ++restarts_without_frame_;
  // Both sides: the sequences restart from 0 together and the sync starts clean.
  for (int s = 0; s < 2; ++s) {
    if (device_[s].streaming()) (void)device_[s].StreamOff();
  }
  FlushSync();
  for (int s = 0; s < 2; ++s) SWBA_RETURN_IF_ERROR(device_[s].StreamOn());
  return Status::Ok();
}

void V4l2StereoCamera::Lose(int side) noexcept {
  (void)side;
  ++stats_.device_lost;
  lost_ = true;
  // Close both: the pair restarts together so sequences and the sync start clean.
  device_[0].Close();
  device_[1].Close();
  FlushSync();
  backoff_ns_ = NextBackoffNs(0, config_.reopen_backoff_initial_ns, config_.reopen_backoff_max_ns);
  next_reopen_ns_ = clock_->NowNs() + backoff_ns_;
}

void V4l2StereoCamera::TryReopen() noexcept {
  if (clock_->NowNs() < next_reopen_ns_) return;
  ++v4l2_stats_.reopen_attempts;
  const char* paths[2] = {config_.left_path, config_.right_path};
  Status st = Status::Ok();
  for (int s = 0; s < 2 && st.ok(); ++s) {
    st = device_[s].Open(paths[s]);
    if (st.ok()) st = SetUp(s);
    if (st.ok()) st = device_[s].StreamOn();
  }
  if (!st.ok()) {
    device_[0].Close();
    device_[1].Close();
    backoff_ns_ = NextBackoffNs(backoff_ns_, config_.reopen_backoff_initial_ns, config_.reopen_backoff_max_ns);
    next_reopen_ns_ = clock_->NowNs() + backoff_ns_;
    return;
  }
  lost_ = false;
  restarts_without_frame_ = 0;
  ++stats_.device_recovered;
}

Status V4l2StereoCamera::Drain(int side) noexcept {
  for (;;) {
    V4l2Frame f;
    const Status st = device_[side].Dequeue(&f);
    if (st.code() == StatusCode::kTimeout) return Status::Ok();
    if (!st.ok()) return st;
    ++v4l2_stats_.buffers_dequeued;
    // An errored buffer's data may be corrupt; a stamp on another clock cannot be matched
    // to the trigger's CLOCK_MONOTONIC pulses (nor to the other camera's stamps).
    const int slot = f.error || !f.monotonic ? -1 : pool_.Acquire(side);
    if (f.error) {
      ++v4l2_stats_.error_buffers;
    } else if (!f.monotonic) {
      ++v4l2_stats_.non_monotonic_stamps;
    } else if (slot < 0) {
      ++stats_.no_buffer_drops;
    } else {
      MutableImageView out = pool_.Image(side, slot);
      const Status c = ConvertToGrey(camera_config_.format, f.data, f.bytes_used, device_[side].bytes_per_line(), out);
      if (!c.ok()) {
        ++v4l2_stats_.conversion_errors;
        pool_.Free(side, slot);
      } else {
        hal::ImageMeta& m = meta_[side][slot];
        m.sequence = f.sequence;
        m.timestamp_ns = f.timestamp_ns;
        m.marks = f.marks;
        m.flags = CheckImage(out.View());
        if ((m.flags & hal::kImageBlack) != 0) ++stats_.black_frames;
        if ((m.flags & hal::kImageSaturated) != 0) ++stats_.saturated_frames;
        pool_.SetState(side, slot, FramePool::State::kQueued);
        restarts_without_frame_ = 0;
        sync_.PushImage(side == 0 ? Side::kLeft : Side::kRight,
                        SyncImage{f.sequence, f.timestamp_ns, static_cast<std::uint32_t>(slot)});
      }
    }
    // Back to the kernel at once: the device never starves while frames are held.
    const Status q = device_[side].Queue(f.index);
    if (!q.ok()) return q;
  }
}

bool V4l2StereoCamera::TakePair(hal::StereoFrame* out) noexcept {
  SyncedPair p;
  if (!sync_.PopPair(&p)) return false;
  const int l = static_cast<int>(p.left.buffer), r = static_cast<int>(p.right.buffer);
  *out = DeliverPair(p, meta_[0][l], meta_[1][r], pair_index_++, &pool_, config_.trigger_stamp_offset_ns);
  ++stats_.pairs_delivered;
  return true;
}

Status V4l2StereoCamera::WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept {
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "WaitPair while not streaming");
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null frame");
  const std::int64_t deadline = clock_->NowNs() + (timeout_ns < 0 ? 0 : timeout_ns);
  for (;;) {
    if (TakePair(out)) return Status::Ok();
    const std::int64_t now = clock_->NowNs();
    if (lost_) {
      TryReopen();
      if (lost_) {
        if (now >= deadline) {
          ++stats_.timeouts;
          return Status(StatusCode::kDeviceLost, "camera still gone; reopen pending");
        }
        const std::int64_t wait = (next_reopen_ns_ < deadline ? next_reopen_ns_ : deadline) - now;
        pollfd none{-1, 0, 0};
        (void)::poll(&none, 0, static_cast<int>(wait / 1000000 + 1));
        continue;
      }
    }
    // Poll in slices of at most 10 ms so trigger records are drained and the sync's
    // deadlines advance even when no frame comes.
    std::int64_t slice = deadline - now;
    if (slice > 10000000) slice = 10000000;
    if (slice < 0) slice = 0;
    pollfd fds[2] = {{device_[0].fd(), POLLIN, 0}, {device_[1].fd(), POLLIN, 0}};
    const int r = ::poll(fds, 2, static_cast<int>((slice + 999999) / 1000000));
    if (r < 0 && errno == EINTR) {
      ++v4l2_stats_.interrupted_polls;
      continue;
    }
    if (r < 0) {
      ++stats_.io_errors;
      return ErrnoStatus(errno, "poll");
    }
    for (int s = 0; s < 2; ++s) {
      const bool error_only = (fds[s].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (fds[s].revents & POLLIN) == 0;
      if (!error_only && (fds[s].revents & POLLIN) == 0) continue;
      // A vanished device reports POLLERR and DQBUF says ENODEV; a queue in error reports
      // POLLERR and DQBUF says EIO.
      const Status st = Drain(s);
      if (st.ok()) continue;
      if (st.code() != StatusCode::kDeviceLost) ++stats_.io_errors;
      // Restarting in place is bounded: a queue that is in error again before any frame
      // came through kMaxRestartsWithoutFrame times is handed to the reopen path.
      if (IsEio(st) && restarts_without_frame_ < kMaxRestartsWithoutFrame && RestartStreams().ok()) continue;
      if (st.code() == StatusCode::kDeviceLost || error_only || IsEio(st)) {
        Lose(s);
        return Status(StatusCode::kDeviceLost, "camera vanished; reopening with backoff",
                      s == 0 ? "left_path" : "right_path");
      }
    }
    if (trigger_ != nullptr) {
      hal::TriggerPulse p;
      while (trigger_->PopPulse(&p)) sync_.PushPulse(p);
    }
    sync_.Advance(clock_->NowNs());
    if (TakePair(out)) return Status::Ok();
    if (clock_->NowNs() >= deadline) {
      ++stats_.timeouts;
      return Status(StatusCode::kTimeout, "no stereo pair within the timeout");
    }
  }
}

Status V4l2StereoCamera::Release(const hal::StereoFrame& frame) noexcept {
  const Status s = configured_ ? pool_.Release(frame.handle)
                               : Status(StatusCode::kFailedPrecondition, "release on a closed camera");
  if (!s.ok()) ++stats_.release_errors;
  return s;
}

hal::CameraStats V4l2StereoCamera::Stats() const noexcept {
  hal::CameraStats s = stats_;
  s.sync = sync_.Counters();
  return s;
}

}  // namespace swba::drivers
