// PairSync: matches left and right frames to trigger pulses (or to each other), pure logic.
//
// Triggered mode: a frame belongs to the pulse whose window
//   [t_pulse + min_latency, t_pulse + max_latency]
// holds its timestamp (the closest window centre wins when windows overlap). A pair is
// produced only when both sides matched one pulse. A pulse is given up when both sides
// have moved on to a newer pulse (frames arrive in order per side, so the missing one can
// no longer come) or when Advance() passes its window end plus a grace period.
// Free-running mode: the fronts of the two queues pair when their stamps differ by at most
// the tolerance; otherwise the older one can never be paired and is dropped.
//
// Every frame that does not end up in a pair is counted in exactly one counter and its
// buffer is handed back through the release callback at once. Queues are bounded; when one
// is full the oldest entry is dropped (counted), so a burst never blocks the producer.
// No allocation, no clock of its own: time only moves through the stamps and Advance().
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/ring_buffer.hpp"
#include "common/status.hpp"
#include "hal/stereo_camera.hpp"
#include "hal/trigger_output.hpp"

namespace swba::drivers {

enum class Side : std::uint8_t { kLeft = 0, kRight = 1 };

struct SyncImage {
  std::uint64_t sequence = 0;     // camera's own frame counter
  std::int64_t timestamp_ns = 0;  // [ns]
  std::uint32_t buffer = 0;       // the driver's buffer id, handed back on release
};

struct SyncedPair {
  SyncImage left;
  SyncImage right;
  bool triggered = false;
  hal::TriggerPulse pulse;  // the matched pulse; free-running: {pair counter, left stamp}
};

struct PairSyncConfig {
  hal::TriggerMode mode = hal::TriggerMode::kExternal;
  std::int64_t min_latency_ns = 0;         // earliest image stamp after its pulse [ns]
  std::int64_t max_latency_ns = 5000000;   // latest image stamp after its pulse [ns]
  std::int64_t tolerance_ns = 2000000;     // free-running: max |t_left - t_right| [ns]
  std::int64_t grace_ns = 20000000;        // wait this long past a window before giving up [ns]
};

// A PairSyncConfig field set to this is derived from the frame rate by ResolveSyncForRate.
inline constexpr std::int64_t kSyncFromRate = INT64_MIN;
// The fractions of the frame period T the derived fields take. The window [0.1 T, 0.9 T]
// fits end-of-frame stamps (exposure + readout after the pulse, both below T at that rate)
// and stays 0.2 T narrower than T, so no stamp fits two pulses; grace 0.8 T; the
// free-running tolerance 0.4 T stays below T / 2, so no stamp fits two neighbours.
inline constexpr double kSyncWindowMinFraction = 0.1;
inline constexpr double kSyncWindowMaxFraction = 0.9;
inline constexpr double kSyncGraceFraction = 0.8;
inline constexpr double kSyncToleranceFraction = 0.4;

// Fills the kSyncFromRate fields of `sync` for frames at `fps` [Hz] and checks the rules
// that depend on the rate: triggered, the window (max - min) narrower than the period;
// free-running, the tolerance below half the period. A refusal's key names the field
// (min_latency_ns, max_latency_ns, tolerance_ns, grace_ns); `sync` is untouched then.
Status ResolveSyncForRate(double fps, PairSyncConfig* sync) noexcept;

// Hands a buffer back to its driver. Called from inside PushImage/PushPulse/Advance/Reset.
using ReleaseFn = void (*)(void* context, Side side, std::uint32_t buffer) noexcept;

class PairSync {
 public:
  static constexpr std::size_t kMaxPendingPulses = 16;
  static constexpr std::size_t kMaxWaitingImages = 8;  // per side
  static constexpr std::size_t kMaxReadyPairs = 4;

  // kInvalidArgument for an empty or inverted window or a non-positive tolerance.
  Status Configure(const PairSyncConfig& config, ReleaseFn release, void* context) noexcept;

  void PushPulse(const hal::TriggerPulse& pulse) noexcept;
  void PushImage(Side side, const SyncImage& image) noexcept;
  // Moves the sync's notion of "now" [ns] forward; gives up what can no longer complete.
  void Advance(std::int64_t now_ns) noexcept;
  // Oldest produced pair; its buffers now belong to the caller.
  bool PopPair(SyncedPair* out) noexcept;
  // Releases everything held (counted as flushed) and forgets sequences and pulses, as
  // after a stream restart. Counters are kept.
  void Reset() noexcept;

  const hal::SyncCounters& Counters() const noexcept { return counters_; }
  const PairSyncConfig& config() const noexcept { return config_; }
  std::size_t PendingPulses() const noexcept { return pending_.size(); }
  std::size_t ReadyPairs() const noexcept { return ready_.size(); }

 private:
  struct PendingPulse {
    hal::TriggerPulse pulse;
    bool has[2];
    SyncImage image[2];
  };

  hal::SideSyncCounters& SideCounters(Side side) noexcept {
    return side == Side::kLeft ? counters_.left : counters_.right;
  }
  void ReleaseImage(Side side, const SyncImage& image) noexcept {
    if (release_ != nullptr) release_(release_context_, side, image.buffer);
  }
  bool InWindow(const hal::TriggerPulse& pulse, std::int64_t t) const noexcept {
    return t >= pulse.time_ns + config_.min_latency_ns && t <= pulse.time_ns + config_.max_latency_ns;
  }
  void Match(Side side, const SyncImage& image) noexcept;
  void MatchFreeRunning() noexcept;
  void Resolve() noexcept;
  void Retire(bool paired) noexcept;
  void EmitPair(const SyncedPair& pair) noexcept;
  void DrainWaiting() noexcept;

  PairSyncConfig config_;
  ReleaseFn release_ = nullptr;
  void* release_context_ = nullptr;
  hal::SyncCounters counters_;

  RingBuffer<PendingPulse, kMaxPendingPulses> pending_;
  RingBuffer<SyncImage, kMaxWaitingImages> waiting_[2];
  RingBuffer<SyncedPair, kMaxReadyPairs> ready_;

  bool have_last_[2] = {false, false};
  std::uint64_t last_sequence_[2] = {0, 0};
  std::int64_t last_stamp_[2] = {0, 0};
  // Time of the newest pulse each side has matched: older pulses cannot get that side.
  bool have_progress_[2] = {false, false};
  std::int64_t progress_ns_[2] = {0, 0};
  bool have_pulse_ = false;
  std::uint64_t last_pulse_sequence_ = 0;
  std::int64_t newest_pulse_ns_ = 0;
  bool have_retired_ = false;
  std::int64_t newest_retired_ns_ = 0;
  bool have_now_ = false;
  std::int64_t now_ns_ = 0;
  std::uint64_t free_pairs_ = 0;
};

}  // namespace swba::drivers
