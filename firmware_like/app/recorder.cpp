#include "firmware_like/app/recorder.hpp"

#include <time.h>

#include <cstdio>

#include "common/alloc_guard.hpp"

namespace swba::app {
namespace {

void FromCamera(const PinholeCamera& cam, const SE3& T_body_camera, double rate_hz, drivers::EurocCameraInfo* out) noexcept {
  const Mat4 m = T_body_camera.Matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out->T_BS[4 * r + c] = m(r, c);
  }
  out->rate_hz = rate_hz;
  out->width = cam.width;
  out->height = cam.height;
  out->intrinsics[0] = cam.fx;
  out->intrinsics[1] = cam.fy;
  out->intrinsics[2] = cam.cx;
  out->intrinsics[3] = cam.cy;
  out->equidistant = cam.model == DistortionModel::kEquidistant;
  out->distortion[0] = cam.k1;
  out->distortion[1] = cam.k2;
  out->distortion[2] = out->equidistant ? cam.k3 : cam.p1;
  out->distortion[3] = out->equidistant ? cam.k4 : cam.p2;
}

// EuRoC's sensor.yaml holds radial-tangential with k1 k2 p1 p2 only, or equidistant.
bool EurocCanHold(const PinholeCamera& cam) noexcept {
  return cam.model == DistortionModel::kEquidistant ||
         (cam.k3 == 0.0 && cam.k4 == 0.0 && cam.k5 == 0.0 && cam.k6 == 0.0);
}

}  // namespace

void EurocCamerasOf(const StereoCalibration& c, double rate_hz, drivers::EurocCameraInfo out[2]) noexcept {
  FromCamera(c.left, c.T_body_left, rate_hz, &out[0]);
  FromCamera(c.right, c.T_body_left * c.T_right_left.Inverse(), rate_hz, &out[1]);
}

Status Recorder::Start(const AppConfig& config, Board* board, drivers::RecordStorage* storage) noexcept {
  if (board == nullptr) return Status(StatusCode::kFailedPrecondition, "recorder needs an initialised board");
  const StereoCalibration& cal = board->calibration();
  if (!EurocCanHold(cal.left) || !EurocCanHold(cal.right)) {
    return Status(StatusCode::kInvalidArgument,
                  "the calibration has OpenCV's k3..k6, which a EuRoC sensor.yaml cannot hold", "record.directory");
  }
  const hal::CameraConfig cc = board->camera().Config();
  drivers::PairRecorderConfig rc;
  rc.directory = config.record.directory;
  rc.queue_slots = config.record.queue_slots;
  rc.png = static_cast<drivers::PngCompression>(config.record.png_compression);
  rc.width = cc.width;
  rc.height = cc.height;
  EurocCamerasOf(cal, cal.rate_hz > 0.0 ? cal.rate_hz : config.fps, rc.cameras);
  // Only a board with ground truth for every frame it makes (sim) records it; a dataset
  // board's truth stays with the dataset.
  rc.with_ground_truth = config.board == BoardKind::kSim;
  const Status s = recorder_.Start(rc, storage);
  if (!s.ok()) return s.key() != nullptr ? s : s.WithKey("record.directory");
  board_ = board;
  return Status::Ok();
}

void Recorder::Offer(const hal::StereoFrame& frame) noexcept {
  if (board_ == nullptr) return;
  drivers::RecordPose pose;
  SE3 T_wc;
  if (board_->GroundTruth(frame, &T_wc)) {
    pose.valid = true;
    const Vec3& t = T_wc.translation();
    const Quat& q = T_wc.rotation().quaternion();
    pose.position_m[0] = t.x();
    pose.position_m[1] = t.y();
    pose.position_m[2] = t.z();
    pose.orientation_xyzw[0] = q.x();
    pose.orientation_xyzw[1] = q.y();
    pose.orientation_xyzw[2] = q.z();
    pose.orientation_xyzw[3] = q.w();
  }
  (void)recorder_.Offer(frame, &pose);
}

void Recorder::FormatHealth(char* out, std::size_t n) const noexcept {
  const drivers::PairRecorderStats s = recorder_.stats();
  using U = unsigned long long;
  const drivers::RecordEnd e = recorder_.end();
  const char* state = e == drivers::RecordEnd::kRecording ? "recording"
                      : e == drivers::RecordEnd::kDiskFull ? "disk_full"
                      : e == drivers::RecordEnd::kWriteError ? "write_error"
                                                             : "stopped";
  std::snprintf(out, n, "rec_written=%llu rec_dropped=%llu rec_not_recorded=%llu rec_state=%s",
                static_cast<U>(s.written), static_cast<U>(s.dropped_oldest), static_cast<U>(s.not_recorded), state);
}

const char* RecordLoopEndName(RecordLoopEnd end) noexcept {
  switch (end) {
    case RecordLoopEnd::kFrames: return "frames";
    case RecordLoopEnd::kEndOfData: return "end_of_data";
    case RecordLoopEnd::kStopRequested: return "stop_requested";
    case RecordLoopEnd::kStartFailed: return "start_failed";
  }
  return "?";
}

namespace {

bool StopAsked(const RecordLoopOptions& o) noexcept { return o.stop_flag != nullptr && *o.stop_flag != 0; }

void OfferAndRelease(Board* board, Recorder* recorder, const RecordLoopOptions& o, const hal::StereoFrame& f,
                     bool wait_for_slot) noexcept {
  if (o.pair_hook != nullptr) o.pair_hook(o.pair_hook_ctx, f);
  // Waiting is only for boards without real time; 1 ms naps until the writer frees a slot.
  while (wait_for_slot && recorder->free_slots() == 0 && recorder->end() == drivers::RecordEnd::kRecording &&
         !StopAsked(o)) {
    timespec ts{0, 1000000};
    nanosleep(&ts, nullptr);
  }
  recorder->Offer(f);
  (void)board->camera().Release(f);
}

}  // namespace

RecordLoopResult RunRecordLoop(Board* board, Recorder* recorder, const RecordLoopOptions& o) noexcept {
  RecordLoopResult r;
  r.start_status = board->Start();
  if (!r.start_status.ok()) {
    r.end = RecordLoopEnd::kStartFailed;
    return r;
  }
  const bool wait = o.wait_on_virtual_time && board->virtual_time();
  const std::uint64_t allocs_at_start = alloc_guard::AllocationCount();
  alloc_guard::Forbid();
  hal::StereoCamera& cam = board->camera();
  const std::int64_t timeout_ns = static_cast<std::int64_t>(o.wait_timeout_ms * 1e6);
  std::uint32_t error_run = 0;
  for (;;) {
    if (StopAsked(o)) {
      r.end = RecordLoopEnd::kStopRequested;
      break;
    }
    if (o.frames > 0 && r.pairs >= o.frames) {
      r.end = RecordLoopEnd::kFrames;
      break;
    }
    hal::StereoFrame f;
    const Status st = cam.WaitPair(timeout_ns, &f);
    if (!st.ok()) {
      if (st.code() == StatusCode::kOutOfRange) {
        r.end = RecordLoopEnd::kEndOfData;
        break;
      }
      ++r.camera_errors;
      if (++error_run >= o.max_consecutive_errors && st.code() != StatusCode::kDeviceLost) {
        (void)board->Stop();
        (void)board->Start();
        ++r.camera_restarts;
        error_run = 0;
      }
      continue;
    }
    error_run = 0;
    OfferAndRelease(board, recorder, o, f, wait);
    ++r.pairs;
  }
  // Stopped by a signal or the data's end: as App::Shutdown, the trigger stops and the frames
  // already exposed are recorded too. After --frames pairs: exactly that many.
  board->StopTrigger();
  for (int i = 0; i < 16 && r.end != RecordLoopEnd::kFrames; ++i) {
    hal::StereoFrame f;
    if (!cam.WaitPair(20000000, &f).ok()) break;
    OfferAndRelease(board, recorder, o, f, wait);
    ++r.pairs;
  }
  (void)board->Stop();
  r.allocations = alloc_guard::AllocationCount() - allocs_at_start;
  alloc_guard::Allow();
  return r;
}

}  // namespace swba::app
