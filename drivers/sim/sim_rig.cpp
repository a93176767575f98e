#include "drivers/sim/sim_rig.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "drivers/support/deliver_pair.hpp"
#include "drivers/support/image_check.hpp"

namespace swba::drivers {
namespace {
constexpr std::int64_t kNever = INT64_MAX;
bool ValidProbability(double p) { return p >= 0.0 && p <= 1.0; }
}  // namespace

SimStereoCamera::SimStereoCamera(const SimRigConfig& config, SimClock* clock, SimTrigger* trigger) noexcept
    : config_(config), clock_(clock), trigger_(trigger) {}

void SimStereoCamera::OnRelease(void* context, Side side, std::uint32_t buffer) noexcept {
  static_cast<SimStereoCamera*>(context)->pool_.Free(side == Side::kLeft ? 0 : 1, static_cast<int>(buffer));
}

double SimStereoCamera::Roll() noexcept {
  // xorshift64*: the fault stream depends on the seed only.
  fault_state_ ^= fault_state_ >> 12;
  fault_state_ ^= fault_state_ << 25;
  fault_state_ ^= fault_state_ >> 27;
  const std::uint64_t r = fault_state_ * 0x2545f4914f6cdd1dull;
  return static_cast<double>(r >> 11) * (1.0 / 9007199254740992.0);
}

Status SimStereoCamera::Open() noexcept {
  const SimFaults& f = config_.faults;
  const double probabilities[] = {f.drop_left, f.drop_right, f.drop_both, f.missed_pulse,
                                  f.lost_pulse_record, f.duplicate_buffer, f.black_frame,
                                  f.saturated_frame, f.timestamp_jump};
  for (double p : probabilities) {
    if (!ValidProbability(p)) {
      return Status(StatusCode::kInvalidArgument, "fault probabilities must be in [0, 1]", "faults");
    }
  }
  if (f.timestamp_jitter_ns < 0 || f.right_delivery_delay_ns < 0 || f.vanish_pulses < 0) {
    return Status(StatusCode::kInvalidArgument, "fault times must not be negative", "faults");
  }
  if (!std::isfinite(f.kidnap_jump_s)) {
    return Status(StatusCode::kInvalidArgument, "kidnap jump must be finite", "kidnap_jump_s");
  }
  SWBA_RETURN_IF_ERROR(world_.Build(config_.scenario, config_.world_seed, config_.calibration));
  fault_state_ = f.seed * 0x9e3779b97f4a7c15ull + 0x7f4a7c15u;
  if (fault_state_ == 0) fault_state_ = 1;
  opened_ = true;
  return Status::Ok();
}

Status SimStereoCamera::Configure(const hal::CameraConfig& config) noexcept {
  if (!opened_) return Status(StatusCode::kFailedPrecondition, "configure before open");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "configure while streaming");
  if (config.format != hal::PixelFormat::kGrey8) {
    return Status(StatusCode::kNotSupported, "the simulated sensor delivers GREY only", "format");
  }
  if (config.width != config_.calibration.width || config.height != config_.calibration.height) {
    return Status(StatusCode::kNotSupported, "size differs from the rig calibration", "width");
  }
  if (!(config.fps > 0.0) || config.fps > 200.0) {
    return Status(StatusCode::kInvalidArgument, "fps must be in (0, 200]", "fps");
  }
  PairSyncConfig sync = config_.sync;
  sync.mode = config.trigger_mode;
  SWBA_RETURN_IF_ERROR(sync_.Configure(sync, &OnRelease, this));
  SWBA_RETURN_IF_ERROR(pool_.Allocate(config_.buffers_per_side, config.width, config.height));
  camera_config_ = config;
  period_ns_ = static_cast<std::int64_t>(1e9 / config.fps);
  configured_ = true;
  return Status::Ok();
}

Status SimStereoCamera::Start() noexcept {
  if (!configured_) return Status(StatusCode::kFailedPrecondition, "start before configure");
  if (streaming_) return Status(StatusCode::kFailedPrecondition, "already streaming");
  camera_sequence_[0] = camera_sequence_[1] = 0;
  next_free_frame_ns_ = clock_->NowNs() + period_ns_;
  device_gone_ = false;
  report_device_lost_ = false;
  streaming_ = true;
  return Status::Ok();
}

void SimStereoCamera::Flush() noexcept {
  for (int s = 0; s < 2; ++s) deliveries_[s].Clear();
  sync_.Reset();
  hal::TriggerPulse p;
  while (trigger_->PopPulse(&p)) {
  }
}

Status SimStereoCamera::Stop() noexcept {
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "not streaming");
  streaming_ = false;
  Flush();
  pool_.FreeAll();
  return Status::Ok();
}

void SimStereoCamera::Close() noexcept {
  if (streaming_) (void)Stop();
  configured_ = false;
  opened_ = false;
}

void SimStereoCamera::Expose(std::int64_t trigger_ns, bool triggered) noexcept {
  const SimFaults& f = config_.faults;
  // Roll every fault for this exposure in a fixed order, so one fault's outcome never
  // shifts the random stream of another (changing one probability keeps the others' events).
  const double r_drop_left = Roll(), r_drop_right = Roll(), r_drop_both = Roll();
  const double r_dup = Roll(), r_black = Roll(), r_sat = Roll(), r_jump = Roll();
  const double r_side = Roll(), r_jitter_l = Roll(), r_jitter_r = Roll();
  const bool drop_both = r_drop_both < f.drop_both;
  const bool drop[2] = {drop_both || r_drop_left < f.drop_left, drop_both || r_drop_right < f.drop_right};
  if (drop_both) {
    ++injected_.dropped_both;
  } else {
    if (drop[0]) ++injected_.dropped_left;
    if (drop[1]) ++injected_.dropped_right;
  }
  const int fault_side = r_side < 0.5 ? 0 : 1;
  const double jitter_roll[2] = {r_jitter_l, r_jitter_r};
  const std::int64_t start[2] = {
      trigger_ns + config_.exposure_delay_ns,
      trigger_ns + config_.exposure_delay_ns + config_.right_extra_delay_ns +
          (triggered ? 0 : config_.free_running_offset_ns)};
  const std::int64_t mid_ns = start[0] + config_.exposure_ns / 2;
  const bool kidnapped = f.kidnap_at_frame >= 0 && exposures_ >= static_cast<std::uint64_t>(f.kidnap_at_frame);
  if (kidnapped && exposures_ == static_cast<std::uint64_t>(f.kidnap_at_frame)) ++injected_.kidnapped;
  ++exposures_;
  const RigPose left_pose = world_.PoseAt(ScenarioTimeS(mid_ns) + (kidnapped ? f.kidnap_jump_s : 0.0));
  for (int s = 0; s < 2; ++s) {
    const std::uint64_t sequence = camera_sequence_[s]++;
    if (drop[s]) continue;
    const int slot = pool_.Acquire(s);
    if (slot < 0) {
      ++stats_.no_buffer_drops;
      continue;
    }
    MutableImageView image = pool_.Image(s, slot);
    const bool black = s == fault_side && r_black < f.black_frame;
    const bool saturated = !black && s == fault_side && r_sat < f.saturated_frame;
    if (black) {
      std::memset(image.data, 0, static_cast<std::size_t>(image.stride) * static_cast<std::size_t>(image.height));
      ++injected_.black;
    } else if (saturated) {
      std::memset(image.data, 255, static_cast<std::size_t>(image.stride) * static_cast<std::size_t>(image.height));
      ++injected_.saturated;
    } else if (config_.render) {
      world_.Render(s == 0 ? left_pose : world_.RightPose(left_pose), config_.noise_amplitude,
                    sequence * 2u + static_cast<std::uint64_t>(s), image);
    } else {
      std::memset(image.data, 128, static_cast<std::size_t>(image.stride) * static_cast<std::size_t>(image.height));
    }
    SlotInfo& info = info_[s][slot];
    info.meta.sequence = sequence;
    info.meta.timestamp_ns = start[s];
    if (f.timestamp_jitter_ns > 0) {
      info.meta.timestamp_ns += static_cast<std::int64_t>((2.0 * jitter_roll[s] - 1.0) *
                                                          static_cast<double>(f.timestamp_jitter_ns));
    }
    if (s == fault_side && r_jump < f.timestamp_jump) {
      info.meta.timestamp_ns += f.timestamp_jump_ns;
      ++injected_.timestamp_jumps;
    }
    info.meta.marks = hal::TimestampMarks::kStartOfExposure;
    info.meta.flags = CheckImage(image.View());
    if ((info.meta.flags & hal::kImageBlack) != 0) ++stats_.black_frames;
    if ((info.meta.flags & hal::kImageSaturated) != 0) ++stats_.saturated_frames;
    info.truth.time_ns = mid_ns;
    info.truth.pose = left_pose;
    const std::int64_t at = start[s] + config_.exposure_ns + config_.readout_ns +
                            (s == 1 ? f.right_delivery_delay_ns : 0);
    Delivery d{at, slot};
    Delivery dropped;
    if (deliveries_[s].PushOverwrite(d, &dropped)) pool_.Free(s, dropped.slot);
    if (s == fault_side && r_dup < f.duplicate_buffer) {
      const int twin = pool_.Acquire(s);
      if (twin >= 0) {
        std::memcpy(pool_.Image(s, twin).data, image.data,
                    static_cast<std::size_t>(image.stride) * static_cast<std::size_t>(image.height));
        info_[s][twin] = info;
        if (deliveries_[s].PushOverwrite(Delivery{at + 1000, twin}, &dropped)) pool_.Free(s, dropped.slot);
        ++injected_.duplicated;
      }
    }
  }
}

bool SimStereoCamera::TakePair(hal::StereoFrame* out) noexcept {
  SyncedPair p;
  if (!sync_.PopPair(&p)) return false;
  const int l = static_cast<int>(p.left.buffer), r = static_cast<int>(p.right.buffer);
  *out = DeliverPair(p, info_[0][l].meta, info_[1][r].meta, pair_index_++, &pool_, config_.trigger_stamp_offset_ns);
  ++stats_.pairs_delivered;
  return true;
}

Status SimStereoCamera::WaitPair(std::int64_t timeout_ns, hal::StereoFrame* out) noexcept {
  if (!streaming_) return Status(StatusCode::kFailedPrecondition, "WaitPair while not streaming");
  if (out == nullptr) return Status(StatusCode::kInvalidArgument, "null frame");
  if (timeout_ns < 0) timeout_ns = 0;
  const std::int64_t deadline = clock_->NowNs() + timeout_ns;
  const bool external = camera_config_.trigger_mode == hal::TriggerMode::kExternal;
  for (;;) {
    if (report_device_lost_) {
      report_device_lost_ = false;
      return Status(StatusCode::kDeviceLost, "simulated camera vanished; it will come back",
                    "vanish_at_pulse");
    }
    if (TakePair(out)) return Status::Ok();
    std::int64_t next = kNever;
    int event = -1;  // 0 pulse, 1 free-running frame, 2/3 left/right delivery, 4 device back
    if (external && trigger_->running() && trigger_->NextPulseNs() < next) {
      next = trigger_->NextPulseNs();
      event = 0;
    }
    if (!external && !device_gone_ && next_free_frame_ns_ < next) {
      next = next_free_frame_ns_;
      event = 1;
    }
    for (int s = 0; s < 2; ++s) {
      if (!deliveries_[s].empty() && deliveries_[s].front().at_ns < next) {
        next = deliveries_[s].front().at_ns;
        event = 2 + s;
      }
    }
    if (device_gone_ && device_back_ns_ < next) {
      next = device_back_ns_;
      event = 4;
    }
    if (next > deadline) {
      clock_->Set(deadline);
      sync_.Advance(deadline);
      if (TakePair(out)) return Status::Ok();
      ++stats_.timeouts;
      return Status(StatusCode::kTimeout, "no stereo pair within the timeout");
    }
    clock_->Set(next);
    switch (event) {
      case 0: {
        const std::uint64_t index = pulses_seen_++;
        const SimFaults& f = config_.faults;
        const double r_missed = Roll(), r_record = Roll();
        const bool record = !(r_record < f.lost_pulse_record);
        if (!record) ++injected_.lost_pulse_records;
        const hal::TriggerPulse pulse = trigger_->Issue(record);
        if (Vanish(index, pulse.time_ns)) continue;
        if (device_gone_) break;
        if (r_missed < f.missed_pulse) {
          ++injected_.missed_pulses;
        } else {
          Expose(pulse.time_ns, true);
        }
        break;
      }
      case 1: {
        // Free-running: frame times play the role of pulses for the vanish fault.
        const std::int64_t t = next_free_frame_ns_;
        next_free_frame_ns_ += period_ns_;
        if (Vanish(pulses_seen_++, t)) continue;
        Expose(t, false);
        break;
      }
      case 2:
      case 3: {
        const int s = event - 2;
        const Delivery d = deliveries_[s].front();
        deliveries_[s].PopFront();
        pool_.SetState(s, d.slot, FramePool::State::kQueued);
        SyncImage image{info_[s][d.slot].meta.sequence, info_[s][d.slot].meta.timestamp_ns,
                        static_cast<std::uint32_t>(d.slot)};
        sync_.PushImage(s == 0 ? Side::kLeft : Side::kRight, image);
        break;
      }
      case 4:
        // Reopened: sequences restart as after STREAMON; the sync forgets the old stream.
        device_gone_ = false;
        camera_sequence_[0] = camera_sequence_[1] = 0;
        sync_.Reset();
        next_free_frame_ns_ = next + period_ns_;
        ++stats_.device_recovered;
        break;
      default:
        break;
    }
    if (!device_gone_) {
      hal::TriggerPulse p;
      while (trigger_->PopPulse(&p)) sync_.PushPulse(p);
    } else {
      hal::TriggerPulse p;
      while (trigger_->PopPulse(&p)) {
      }
    }
    // The sync learns the time of the event, not the clock: after the consumer stalled
    // (the clock ran ahead), the events in between are replayed in their own order, as the
    // frames a real driver finds queued, instead of being given up at once.
    sync_.Advance(std::min(next, clock_->NowNs()));
  }
}

bool SimStereoCamera::Vanish(std::uint64_t index, std::int64_t t_ns) noexcept {
  const SimFaults& f = config_.faults;
  if (f.vanish_at_pulse < 0 || index != static_cast<std::uint64_t>(f.vanish_at_pulse)) return false;
  // The device disappears: everything in flight is lost, the driver reports it once.
  device_gone_ = true;
  device_back_ns_ = t_ns + f.vanish_pulses * period_ns_;
  ++injected_.vanished;
  ++stats_.device_lost;
  Flush();
  for (int s = 0; s < 2; ++s) {
    for (int i = 0; i < pool_.slots(); ++i) {
      if (pool_.GetState(s, i) != FramePool::State::kHeld) pool_.Free(s, i);
    }
  }
  report_device_lost_ = true;
  return true;
}

bool SimStereoCamera::HeldSlots(const hal::StereoFrame& frame, int* left_slot) const noexcept {
  if (frame.handle == 0 || !configured_) return false;
  const int l = static_cast<int>(frame.handle & 0xfu);
  const int r = static_cast<int>((frame.handle >> 4) & 0xfu);
  if (l >= pool_.slots() || r >= pool_.slots()) return false;
  if (pool_.GetState(0, l) != FramePool::State::kHeld || pool_.GetState(1, r) != FramePool::State::kHeld) {
    return false;
  }
  *left_slot = l;
  return true;
}

Status SimStereoCamera::Release(const hal::StereoFrame& frame) noexcept {
  const Status s = configured_ ? pool_.Release(frame.handle)
                               : Status(StatusCode::kFailedPrecondition, "release on a closed camera");
  if (!s.ok()) ++stats_.release_errors;
  return s;
}

Status SimStereoCamera::GroundTruth(const hal::StereoFrame& frame, SimGroundTruth* out) const noexcept {
  int l = 0;
  if (!HeldSlots(frame, &l)) return Status(StatusCode::kNotFound, "frame is not held");
  *out = info_[0][l].truth;
  return Status::Ok();
}

Status SimStereoCamera::Observations(const hal::StereoFrame& frame, VectorRef<GtObservation>& out) const noexcept {
  int l = 0;
  if (!HeldSlots(frame, &l)) return Status(StatusCode::kNotFound, "frame is not held");
  if (world_.Observe(info_[0][l].truth.pose, out) > 0) {
    return Status(StatusCode::kCapacityExceeded, "more visible points than the output holds");
  }
  return Status::Ok();
}

hal::CameraStats SimStereoCamera::Stats() const noexcept {
  hal::CameraStats s = stats_;
  s.sync = sync_.Counters();
  return s;
}

}  // namespace swba::drivers
