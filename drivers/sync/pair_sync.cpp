#include "drivers/sync/pair_sync.hpp"

namespace swba::drivers {
namespace {
constexpr int Index(Side side) { return side == Side::kLeft ? 0 : 1; }
constexpr Side kSides[2] = {Side::kLeft, Side::kRight};
std::int64_t Abs(std::int64_t v) { return v < 0 ? -v : v; }
// Stamps inside +-kMaxTimestampNs keep every sum and difference below in int64 range.
bool SaneStamp(std::int64_t t) { return t >= -hal::kMaxTimestampNs && t <= hal::kMaxTimestampNs; }
bool SaneSpan(std::int64_t v) { return v >= -hal::kMaxSyncSpanNs && v <= hal::kMaxSyncSpanNs; }
}  // namespace

Status ResolveSyncForRate(double fps, PairSyncConfig* sync) noexcept {
  if (!(fps > 0.0) || fps > 1e6) return Status(StatusCode::kInvalidArgument, "frame rate must be in (0, 1e6] Hz", "fps");
  const double period = 1e9 / fps;
  PairSyncConfig c = *sync;
  auto derive = [period](std::int64_t* field, double fraction) {
    if (*field == kSyncFromRate) *field = static_cast<std::int64_t>(fraction * period + 0.5);
  };
  derive(&c.min_latency_ns, kSyncWindowMinFraction);
  derive(&c.max_latency_ns, kSyncWindowMaxFraction);
  derive(&c.grace_ns, kSyncGraceFraction);
  derive(&c.tolerance_ns, kSyncToleranceFraction);
  if (!SaneSpan(c.min_latency_ns) || !SaneSpan(c.max_latency_ns) || !SaneSpan(c.tolerance_ns) ||
      !SaneSpan(c.grace_ns)) {
    return Status(StatusCode::kInvalidArgument, "latency, tolerance and grace must be within +-2^60 ns",
                  "max_latency_ns");
  }
  if (c.mode == hal::TriggerMode::kExternal) {
    if (c.max_latency_ns < c.min_latency_ns) {
      return Status(StatusCode::kInvalidArgument, "latency window is inverted (max < min)", "max_latency_ns");
    }
    if (static_cast<double>(c.max_latency_ns - c.min_latency_ns) >= period) {
      return Status(StatusCode::kInvalidArgument,
                    "latency window (max - min) must be narrower than the frame period (1 / fps)", "max_latency_ns");
    }
  } else if (c.tolerance_ns <= 0 || static_cast<double>(c.tolerance_ns) >= 0.5 * period) {
    return Status(StatusCode::kInvalidArgument,
                  "free-running tolerance must be positive and below half the frame period (1 / fps)", "tolerance_ns");
  }
  if (c.grace_ns < 0) return Status(StatusCode::kInvalidArgument, "grace period must not be negative", "grace_ns");
  *sync = c;
  return Status::Ok();
}

Status PairSync::Configure(const PairSyncConfig& config, ReleaseFn release, void* context) noexcept {
  if (config.mode == hal::TriggerMode::kExternal && config.max_latency_ns < config.min_latency_ns) {
    return Status(StatusCode::kInvalidArgument, "latency window is inverted (max < min)",
                  "max_latency_ns");
  }
  if (config.mode == hal::TriggerMode::kFreeRunning && config.tolerance_ns <= 0) {
    return Status(StatusCode::kInvalidArgument, "free-running tolerance must be positive",
                  "tolerance_ns");
  }
  if (!SaneSpan(config.min_latency_ns) || !SaneSpan(config.max_latency_ns) || !SaneSpan(config.tolerance_ns) ||
      !SaneSpan(config.grace_ns)) {
    return Status(StatusCode::kInvalidArgument, "latency, tolerance and grace must be within +-2^60 ns",
                  "max_latency_ns");
  }
  if (config.grace_ns < 0) {
    return Status(StatusCode::kInvalidArgument, "grace period must not be negative", "grace_ns");
  }
  Reset();
  config_ = config;
  release_ = release;
  release_context_ = context;
  counters_ = hal::SyncCounters{};
  return Status::Ok();
}

void PairSync::Reset() noexcept {
  SyncedPair pair;
  while (ready_.TryPop(&pair)) {
    ReleaseImage(Side::kLeft, pair.left);
    ReleaseImage(Side::kRight, pair.right);
    counters_.flushed_frames += 2;
  }
  PendingPulse p;
  while (pending_.TryPop(&p)) {
    for (Side s : kSides) {
      if (p.has[Index(s)]) {
        ReleaseImage(s, p.image[Index(s)]);
        ++counters_.flushed_frames;
      }
    }
  }
  for (Side s : kSides) {
    SyncImage image;
    while (waiting_[Index(s)].TryPop(&image)) {
      ReleaseImage(s, image);
      ++counters_.flushed_frames;
    }
    have_last_[Index(s)] = false;
    have_progress_[Index(s)] = false;
  }
  have_pulse_ = false;
  have_retired_ = false;
  have_now_ = false;
}

void PairSync::PushPulse(const hal::TriggerPulse& pulse) noexcept {
  if (config_.mode != hal::TriggerMode::kExternal) return;
  ++counters_.trigger_pulses;
  if (!SaneStamp(pulse.time_ns)) {
    ++counters_.trigger_rejected;  // a corrupt record: its window would not fit int64
    return;
  }
  if (have_pulse_) {
    if (pulse.sequence <= last_pulse_sequence_ || pulse.time_ns <= newest_pulse_ns_) {
      ++counters_.trigger_rejected;
      return;
    }
    counters_.trigger_sequence_gaps += pulse.sequence - last_pulse_sequence_ - 1;
  }
  have_pulse_ = true;
  last_pulse_sequence_ = pulse.sequence;
  newest_pulse_ns_ = pulse.time_ns;
  if (pending_.full()) {
    // Drop oldest: the trigger must never wait for the consumer.
    ++counters_.trigger_overflow;
    Retire(false);
  }
  PendingPulse p{};
  p.pulse = pulse;
  (void)pending_.TryPush(p);
  DrainWaiting();
  Resolve();
}

void PairSync::DrainWaiting() noexcept {
  for (Side s : kSides) {
    auto& queue = waiting_[Index(s)];
    // Waiting images are in stamp order; match or classify from the oldest.
    while (!queue.empty()) {
      const SyncImage image = queue.front();
      bool matchable = false;
      for (std::size_t i = 0; i < pending_.size(); ++i) {
        if (InWindow(pending_[i].pulse, image.timestamp_ns)) matchable = true;
      }
      if (matchable) {
        queue.PopFront();
        Match(s, image);
        continue;
      }
      if (newest_pulse_ns_ + config_.min_latency_ns > image.timestamp_ns) {
        // A newer pulse's window starts after the image: no pulse can ever match it.
        queue.PopFront();
        ++SideCounters(s).unmatched;
        ReleaseImage(s, image);
        continue;
      }
      break;
    }
  }
}

void PairSync::PushImage(Side side, const SyncImage& image) noexcept {
  const int k = Index(side);
  hal::SideSyncCounters& c = SideCounters(side);
  ++c.frames;
  if (!SaneStamp(image.timestamp_ns)) {
    ++c.out_of_order;  // a corrupt stamp cannot be ordered against anything
    ReleaseImage(side, image);
    return;
  }
  if (have_last_[k]) {
    if (image.sequence == last_sequence_[k] || image.timestamp_ns == last_stamp_[k]) {
      ++c.duplicated;
      ReleaseImage(side, image);
      return;
    }
    if (image.sequence < last_sequence_[k] || image.timestamp_ns < last_stamp_[k]) {
      ++c.out_of_order;
      ReleaseImage(side, image);
      return;
    }
    c.sequence_gaps += image.sequence - last_sequence_[k] - 1;
  }
  have_last_[k] = true;
  last_sequence_[k] = image.sequence;
  last_stamp_[k] = image.timestamp_ns;

  if (config_.mode == hal::TriggerMode::kFreeRunning) {
    SyncImage dropped;
    if (waiting_[k].PushOverwrite(image, &dropped)) {
      ++c.queue_overflow;
      ReleaseImage(side, dropped);
    }
    MatchFreeRunning();
    return;
  }
  Match(side, image);
  Resolve();
}

void PairSync::Match(Side side, const SyncImage& image) noexcept {
  const int k = Index(side);
  hal::SideSyncCounters& c = SideCounters(side);
  const std::int64_t centre = (config_.min_latency_ns + config_.max_latency_ns) / 2;
  std::size_t best = pending_.size();
  std::int64_t best_distance = 0;
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    const hal::TriggerPulse& pulse = pending_[i].pulse;
    if (!InWindow(pulse, image.timestamp_ns)) continue;
    const std::int64_t d = Abs(image.timestamp_ns - (pulse.time_ns + centre));
    if (best == pending_.size() || d < best_distance) {
      best = i;
      best_distance = d;
    }
  }
  if (best < pending_.size()) {
    PendingPulse& p = pending_[best];
    if (p.has[k]) {
      ++c.duplicated;  // a second frame in one pulse's window
      ReleaseImage(side, image);
      return;
    }
    p.has[k] = true;
    p.image[k] = image;
    if (!have_progress_[k] || p.pulse.time_ns > progress_ns_[k]) {
      have_progress_[k] = true;
      progress_ns_[k] = p.pulse.time_ns;
    }
    return;
  }
  if (have_retired_ && image.timestamp_ns <= newest_retired_ns_ + config_.max_latency_ns) {
    ++c.late;  // its pulse was already paired or given up
    ReleaseImage(side, image);
    return;
  }
  if (have_pulse_ && newest_pulse_ns_ + config_.min_latency_ns > image.timestamp_ns) {
    ++c.unmatched;
    ReleaseImage(side, image);
    return;
  }
  // Its pulse record may still come (the trigger thread runs on its own).
  SyncImage dropped;
  if (waiting_[k].PushOverwrite(image, &dropped)) {
    ++c.queue_overflow;
    ReleaseImage(side, dropped);
  }
}

void PairSync::EmitPair(const SyncedPair& pair) noexcept {
  SyncedPair dropped;
  if (ready_.PushOverwrite(pair, &dropped)) {
    ++counters_.output_overflow;
    ReleaseImage(Side::kLeft, dropped.left);
    ReleaseImage(Side::kRight, dropped.right);
  }
  ++counters_.pairs;
}

void PairSync::Retire(bool paired) noexcept {
  const PendingPulse& f = pending_.front();
  if (paired) {
    SyncedPair pair;
    pair.left = f.image[0];
    pair.right = f.image[1];
    pair.triggered = true;
    pair.pulse = f.pulse;
    EmitPair(pair);
  } else {
    if (f.has[0] && !f.has[1]) ++counters_.dropped_right;
    if (!f.has[0] && f.has[1]) ++counters_.dropped_left;
    if (!f.has[0] && !f.has[1]) ++counters_.dropped_both;
    for (Side s : kSides) {
      if (f.has[Index(s)]) ReleaseImage(s, f.image[Index(s)]);
    }
  }
  have_retired_ = true;
  newest_retired_ns_ = f.pulse.time_ns;
  pending_.PopFront();
}

void PairSync::Resolve() noexcept {
  while (!pending_.empty()) {
    const PendingPulse& f = pending_.front();
    if (f.has[0] && f.has[1]) {
      Retire(true);
      continue;
    }
    const bool expired =
        have_now_ && now_ns_ > f.pulse.time_ns + config_.max_latency_ns + config_.grace_ns;
    bool final_side[2];
    for (int k = 0; k < 2; ++k) {
      final_side[k] = f.has[k] || expired || (have_progress_[k] && progress_ns_[k] > f.pulse.time_ns);
    }
    if (final_side[0] && final_side[1]) {
      Retire(false);
      continue;
    }
    break;
  }
}

void PairSync::MatchFreeRunning() noexcept {
  auto& left = waiting_[0];
  auto& right = waiting_[1];
  while (!left.empty() && !right.empty()) {
    const SyncImage l = left.front();
    const SyncImage r = right.front();
    const std::int64_t dt = l.timestamp_ns - r.timestamp_ns;
    if (Abs(dt) <= config_.tolerance_ns) {
      left.PopFront();
      right.PopFront();
      SyncedPair pair;
      pair.left = l;
      pair.right = r;
      pair.triggered = false;
      pair.pulse.sequence = free_pairs_++;
      pair.pulse.time_ns = l.timestamp_ns;
      EmitPair(pair);
    } else if (dt < 0) {
      left.PopFront();  // every later right frame is newer still: this left has no partner
      ++counters_.dropped_right;
      ReleaseImage(Side::kLeft, l);
    } else {
      right.PopFront();
      ++counters_.dropped_left;
      ReleaseImage(Side::kRight, r);
    }
  }
}

void PairSync::Advance(std::int64_t now_ns) noexcept {
  if (!have_now_ || now_ns > now_ns_) {
    have_now_ = true;
    now_ns_ = now_ns;
  }
  for (Side s : kSides) {
    auto& queue = waiting_[Index(s)];
    const std::int64_t wait_ns =
        config_.grace_ns + (config_.mode == hal::TriggerMode::kFreeRunning ? config_.tolerance_ns : 0);
    while (!queue.empty() && now_ns_ > queue.front().timestamp_ns + wait_ns) {
      const SyncImage image = queue.front();
      queue.PopFront();
      if (config_.mode == hal::TriggerMode::kFreeRunning) {
        // The other side never delivered a partner in time.
        if (s == Side::kLeft) {
          ++counters_.dropped_right;
        } else {
          ++counters_.dropped_left;
        }
      } else {
        ++SideCounters(s).unmatched;  // no pulse record came for it
      }
      ReleaseImage(s, image);
    }
  }
  if (config_.mode == hal::TriggerMode::kExternal) Resolve();
}

bool PairSync::PopPair(SyncedPair* out) noexcept { return ready_.TryPop(out); }

}  // namespace swba::drivers
