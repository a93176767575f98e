// Pair sync: every fault class with exact counters, and every released buffer accounted for.
#include <string>
#include <vector>

#include "drivers/sync/pair_sync.hpp"
#include "test_support.hpp"

using swba::drivers::PairSync;
using swba::drivers::PairSyncConfig;
using swba::drivers::Side;
using swba::drivers::SyncedPair;
using swba::drivers::SyncImage;
using swba::hal::TriggerPulse;

namespace {

constexpr std::int64_t kMs = 1000000;
constexpr std::int64_t kPeriod = 50 * kMs;  // 20 Hz

struct Harness {
  PairSync sync;
  std::vector<std::pair<Side, std::uint32_t>> released;
  std::vector<SyncedPair> pairs;

  static void OnRelease(void* ctx, Side side, std::uint32_t buffer) noexcept {
    static_cast<Harness*>(ctx)->released.emplace_back(side, buffer);
  }
  explicit Harness(PairSyncConfig config = Triggered()) {
    REQUIRE_OK(sync.Configure(config, &OnRelease, this));
  }
  static PairSyncConfig Triggered() {
    PairSyncConfig c;
    c.min_latency_ns = 1 * kMs;
    c.max_latency_ns = 20 * kMs;
    c.grace_ns = 10 * kMs;
    return c;
  }
  static PairSyncConfig Free() {
    PairSyncConfig c;
    c.mode = swba::hal::TriggerMode::kFreeRunning;
    c.tolerance_ns = 2 * kMs;
    c.grace_ns = 10 * kMs;
    return c;
  }
  void Pulse(std::uint64_t seq) { sync.PushPulse(TriggerPulse{seq, static_cast<std::int64_t>(seq) * kPeriod}); }
  // Frame k of a side, stamped `latency` after pulse k; buffer id encodes side and k.
  void Image(Side side, std::uint64_t k, std::int64_t latency = 5 * kMs, std::uint64_t seq = ~0ull) {
    SyncImage im;
    im.sequence = seq == ~0ull ? k : seq;
    im.timestamp_ns = static_cast<std::int64_t>(k) * kPeriod + latency;
    im.buffer = static_cast<std::uint32_t>(k) * 2u + (side == Side::kRight ? 1u : 0u);
    sync.PushImage(side, im);
  }
  void Drain() {
    SyncedPair p;
    while (sync.PopPair(&p)) pairs.push_back(p);
  }
  void Frame(std::uint64_t k) {
    Pulse(k);
    Image(Side::kLeft, k);
    Image(Side::kRight, k, 6 * kMs);
    Drain();
  }
  const swba::hal::SyncCounters& C() const { return sync.Counters(); }
};

// Nothing is lost silently: once the sync holds nothing, every frame offered is either in a
// popped pair or was released exactly once, and every release is explained by one counter.
void CheckAccounting(const Harness& h) {
  const auto& c = h.C();
  const auto lost = [](const swba::hal::SideSyncCounters& s) {
    return s.unmatched + s.duplicated + s.out_of_order + s.late + s.queue_overflow;
  };
  REQUIRE(h.sync.PendingPulses() == 0);
  CHECK(h.released.size() == c.dropped_left + c.dropped_right + lost(c.left) + lost(c.right) +
                                 c.flushed_frames + 2 * c.output_overflow);
  CHECK(c.left.frames + c.right.frames == 2 * h.pairs.size() + h.released.size());
  for (const auto& p : h.pairs) {
    CHECK(p.left.buffer % 2 == 0);
    CHECK(p.right.buffer % 2 == 1);
  }
}

}  // namespace

TEST_CASE("sync: clean triggered stream pairs every pulse in order") {
  Harness h;
  for (std::uint64_t k = 0; k < 100; ++k) h.Frame(k);
  REQUIRE(h.pairs.size() == 100);
  for (std::uint64_t k = 0; k < 100; ++k) {
    CHECK(h.pairs[k].pulse.sequence == k);
    CHECK(h.pairs[k].left.sequence == k);
    CHECK(h.pairs[k].right.sequence == k);
    CHECK(h.pairs[k].triggered);
  }
  const auto& c = h.C();
  CHECK(c.pairs == 100);
  CHECK(c.dropped_left == 0);
  CHECK(c.dropped_right == 0);
  CHECK(c.dropped_both == 0);
  CHECK(c.left.sequence_gaps == 0);
  CHECK(h.released.empty());
  CheckAccounting(h);
}

TEST_CASE("sync: config validation") {
  PairSync s;
  PairSyncConfig c;
  c.min_latency_ns = 10;
  c.max_latency_ns = 5;
  CHECK(s.Configure(c, nullptr, nullptr).code() == swba::StatusCode::kInvalidArgument);
  c = PairSyncConfig{};
  c.mode = swba::hal::TriggerMode::kFreeRunning;
  c.tolerance_ns = 0;
  CHECK(s.Configure(c, nullptr, nullptr).code() == swba::StatusCode::kInvalidArgument);
  c = PairSyncConfig{};
  c.grace_ns = -1;
  CHECK(s.Configure(c, nullptr, nullptr).code() == swba::StatusCode::kInvalidArgument);
}

TEST_CASE("sync: a dropped left frame never pairs the right one with the wrong left") {
  Harness h;
  for (std::uint64_t k = 0; k < 10; ++k) {
    h.Pulse(k);
    if (k != 4) h.Image(Side::kLeft, k);
    h.Image(Side::kRight, k, 6 * kMs);
    h.Drain();
  }
  REQUIRE(h.pairs.size() == 9);
  for (const auto& p : h.pairs) CHECK(p.left.sequence == p.right.sequence);
  const auto& c = h.C();
  CHECK(c.dropped_left == 1);
  CHECK(c.dropped_right == 0);
  CHECK(c.left.sequence_gaps == 1);
  CHECK(c.right.sequence_gaps == 0);
  REQUIRE(h.released.size() == 1);
  CHECK(h.released[0] == std::make_pair(Side::kRight, std::uint32_t{9}));
  CheckAccounting(h);
}

TEST_CASE("sync: a dropped right frame is counted and its left released") {
  Harness h;
  for (std::uint64_t k = 0; k < 10; ++k) {
    h.Pulse(k);
    h.Image(Side::kLeft, k);
    if (k != 3 && k != 7) h.Image(Side::kRight, k, 6 * kMs);
    h.Drain();
  }
  CHECK(h.pairs.size() == 8);
  CHECK(h.C().dropped_right == 2);
  CHECK(h.C().right.sequence_gaps == 2);
  CHECK(h.C().dropped_left == 0);
  CheckAccounting(h);
}

TEST_CASE("sync: a pulse with no frame at all (missed pulse) is dropped_both") {
  Harness h;
  for (std::uint64_t k = 0; k < 10; ++k) {
    h.Pulse(k);
    if (k != 5) {
      h.Image(Side::kLeft, k, 5 * kMs, k < 5 ? k : k - 1);
      h.Image(Side::kRight, k, 6 * kMs, k < 5 ? k : k - 1);
    }
    h.Drain();
  }
  CHECK(h.pairs.size() == 9);
  CHECK(h.C().dropped_both == 1);
  CHECK(h.C().left.sequence_gaps == 0);  // the cameras never saw the pulse
  CheckAccounting(h);
}

TEST_CASE("sync: the last pulse is given up only after its window plus grace") {
  Harness h;
  h.Frame(0);
  h.Pulse(1);
  h.Image(Side::kLeft, 1);
  h.sync.Advance(1 * kPeriod + 20 * kMs + 10 * kMs);  // exactly at the deadline: still waits
  CHECK(h.sync.PendingPulses() == 1);
  h.sync.Advance(1 * kPeriod + 20 * kMs + 10 * kMs + 1);
  CHECK(h.sync.PendingPulses() == 0);
  CHECK(h.C().dropped_right == 1);
  h.Drain();
  CheckAccounting(h);
}

TEST_CASE("sync: a frame outside every window is unmatched") {
  Harness h;
  h.Frame(0);
  h.Pulse(1);
  h.Image(Side::kLeft, 1, 30 * kMs);  // beyond max latency of pulse 1, before pulse 2
  h.Image(Side::kRight, 1, 6 * kMs);
  h.Pulse(2);  // now no pulse can match the left frame
  h.Image(Side::kLeft, 2, 5 * kMs, 2);
  h.Image(Side::kRight, 2, 6 * kMs, 2);
  h.Drain();
  CHECK(h.C().left.unmatched == 1);
  CHECK(h.C().dropped_left == 1);  // pulse 1 got only its right frame
  CHECK(h.pairs.size() == 2);
  CheckAccounting(h);
}

TEST_CASE("sync: a frame before its pulse record waits, then matches") {
  Harness h;
  h.Image(Side::kLeft, 0);
  h.Image(Side::kRight, 0, 6 * kMs);
  CHECK(h.pairs.empty());
  h.Pulse(0);
  h.Drain();
  CHECK(h.pairs.size() == 1);
  CheckAccounting(h);
}

TEST_CASE("sync: a frame whose pulse record never comes is unmatched after the grace period") {
  Harness h;
  h.Frame(0);
  h.Image(Side::kLeft, 1);
  h.sync.Advance(1 * kPeriod + 5 * kMs + 10 * kMs + 1);
  CHECK(h.C().left.unmatched == 1);
  CheckAccounting(h);
}

TEST_CASE("sync: duplicated buffers (same sequence, same stamp, two in one window)") {
  Harness h;
  h.Pulse(0);
  h.Image(Side::kLeft, 0);
  h.Image(Side::kLeft, 0);  // same sequence and stamp
  SyncImage twin;
  twin.sequence = 1;
  twin.timestamp_ns = 7 * kMs;  // another frame inside pulse 0's window
  twin.buffer = 100;
  h.sync.PushImage(Side::kLeft, twin);
  h.Image(Side::kRight, 0, 6 * kMs);
  h.Drain();
  CHECK(h.pairs.size() == 1);
  CHECK(h.C().left.duplicated == 2);
  CheckAccounting(h);
}

TEST_CASE("sync: out-of-order frames are refused") {
  Harness h;
  h.Frame(0);
  h.Frame(1);
  h.Pulse(2);
  h.Image(Side::kLeft, 2);
  h.Image(Side::kLeft, 1, 5 * kMs, 1);  // a stale frame delivered late: same seq as before? no: 1 < 2
  h.Image(Side::kRight, 2, 6 * kMs);
  h.Drain();
  CHECK(h.C().left.duplicated + h.C().left.out_of_order == 1);
  SyncImage back;
  back.sequence = 10;
  back.timestamp_ns = 1;  // newer sequence, older stamp
  h.sync.PushImage(Side::kRight, back);
  CHECK(h.C().right.out_of_order == 1);
  CHECK(h.pairs.size() == 3);
  CheckAccounting(h);
}

TEST_CASE("sync: a frame for a pulse already given up is late") {
  Harness h;
  h.Pulse(0);
  h.Image(Side::kLeft, 0);
  h.sync.Advance(0 * kPeriod + 31 * kMs);  // give pulse 0 up
  CHECK(h.C().dropped_right == 1);
  h.Image(Side::kRight, 0, 6 * kMs);  // arrives after the deadline
  CHECK(h.C().right.late == 1);
  h.Frame(1);
  CHECK(h.pairs.size() == 1);
  CheckAccounting(h);
}

TEST_CASE("sync: one side delayed by a whole frame still pairs correctly") {
  Harness h;
  h.Pulse(0);
  h.Image(Side::kLeft, 0);
  for (std::uint64_t k = 1; k < 20; ++k) {
    h.Pulse(k);
    h.Image(Side::kLeft, k);
    h.Image(Side::kRight, k - 1, 6 * kMs);  // right delivered one period late
    h.Drain();
  }
  h.Image(Side::kRight, 19, 6 * kMs);
  h.Drain();
  REQUIRE(h.pairs.size() == 20);
  for (std::uint64_t k = 0; k < 20; ++k) {
    CHECK(h.pairs[k].left.sequence == k);
    CHECK(h.pairs[k].right.sequence == k);
  }
  CheckAccounting(h);
}

TEST_CASE("sync: missing pulse records are sequence gaps, frames then unmatched") {
  Harness h;
  h.Frame(0);
  // Pulse 1's record is lost (ring overrun): its frames have no pulse.
  h.Image(Side::kLeft, 1);
  h.Image(Side::kRight, 1, 6 * kMs);
  h.Frame(2);
  CHECK(h.C().trigger_sequence_gaps == 1);
  CHECK(h.C().left.unmatched == 1);
  CHECK(h.C().right.unmatched == 1);
  CHECK(h.pairs.size() == 2);
  CheckAccounting(h);
}

TEST_CASE("sync: backwards pulse records are rejected") {
  Harness h;
  h.Frame(0);
  h.Frame(1);
  h.Pulse(1);
  h.Pulse(0);
  CHECK(h.C().trigger_rejected == 2);
  h.Frame(2);
  CHECK(h.pairs.size() == 3);
  CheckAccounting(h);
}

TEST_CASE("sync: pending pulse queue overflow drops the oldest, never blocks") {
  Harness h;
  for (std::uint64_t k = 0; k < PairSync::kMaxPendingPulses + 3; ++k) h.Pulse(k);
  CHECK(h.C().trigger_overflow == 3);
  CHECK(h.C().dropped_both == 3);
  CHECK(h.sync.PendingPulses() == PairSync::kMaxPendingPulses);
  h.sync.Advance(100 * kPeriod);
  CHECK(h.sync.PendingPulses() == 0);
  CHECK(h.C().dropped_both == PairSync::kMaxPendingPulses + 3);
  CheckAccounting(h);
}

TEST_CASE("sync: unread pairs overflow drops the oldest pair") {
  Harness h;
  for (std::uint64_t k = 0; k < PairSync::kMaxReadyPairs + 2; ++k) {
    h.Pulse(k);
    h.Image(Side::kLeft, k);
    h.Image(Side::kRight, k, 6 * kMs);
  }
  CHECK(h.C().output_overflow == 2);
  h.Drain();
  REQUIRE(h.pairs.size() == PairSync::kMaxReadyPairs);
  CHECK(h.pairs.front().pulse.sequence == 2);
  CheckAccounting(h);
}

TEST_CASE("sync: waiting queue overflow drops the oldest frame") {
  Harness h;
  // No pulses at all: frames wait for records that never come.
  for (std::uint64_t k = 0; k < PairSync::kMaxWaitingImages + 2; ++k) h.Image(Side::kLeft, k);
  CHECK(h.C().left.queue_overflow == 2);
  h.sync.Reset();
  CHECK(h.C().flushed_frames == PairSync::kMaxWaitingImages);
  CheckAccounting(h);
}

TEST_CASE("sync: Reset flushes held frames and forgets sequences") {
  Harness h;
  h.Frame(0);
  h.Pulse(1);
  h.Image(Side::kLeft, 1);
  h.sync.Reset();
  CHECK(h.C().flushed_frames == 1);
  // The stream restarts: sequences and pulses begin again from 0 without faults.
  h.Frame(0);
  CHECK(h.pairs.size() == 2);
  CHECK(h.C().left.out_of_order == 0);
  CHECK(h.C().trigger_rejected == 0);
  CheckAccounting(h);
}

TEST_CASE("sync: overlapping windows pick the closest window centre") {
  PairSyncConfig c = Harness::Triggered();
  c.min_latency_ns = 0;
  c.max_latency_ns = 60 * kMs;  // wider than a period: windows overlap
  Harness h(c);
  h.Pulse(0);
  h.Pulse(1);
  h.Image(Side::kLeft, 1, 30 * kMs);   // centre of pulse 1's window
  h.Image(Side::kRight, 1, 31 * kMs);
  h.sync.Advance(200 * kMs);
  h.Drain();
  REQUIRE(h.pairs.size() == 1);
  CHECK(h.pairs[0].pulse.sequence == 1);
  CHECK(h.C().dropped_both == 1);
  CheckAccounting(h);
}

TEST_CASE("sync: randomised stream keeps exact accounting and never mispairs") {
  Harness h;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uint64_t seq[2] = {0, 0};
  for (std::uint64_t k = 0; k < 3000; ++k) {
    const bool missed = u(rng) < 0.02;
    h.Pulse(k);
    for (Side s : {Side::kLeft, Side::kRight}) {
      const int i = s == Side::kLeft ? 0 : 1;
      if (missed) continue;
      const bool drop = u(rng) < 0.05;
      const std::uint64_t my_seq = seq[i]++;
      if (drop) continue;
      SyncImage im;
      im.sequence = my_seq;
      im.timestamp_ns = static_cast<std::int64_t>(k) * kPeriod + 3 * kMs +
                        static_cast<std::int64_t>(u(rng) * 10.0 * kMs);
      im.buffer = static_cast<std::uint32_t>(k) * 2u + static_cast<std::uint32_t>(i);
      h.sync.PushImage(s, im);
      if (u(rng) < 0.01) h.sync.PushImage(s, im);  // duplicate
    }
    h.sync.Advance(static_cast<std::int64_t>(k) * kPeriod);
    h.Drain();
  }
  h.sync.Advance(4000 * kPeriod);
  h.Drain();
  for (const auto& p : h.pairs) CHECK(p.left.buffer / 2 == p.right.buffer / 2);
  CHECK(h.pairs.size() > 2500);
  CheckAccounting(h);
}

TEST_CASE("sync: free-running mode pairs by tolerance") {
  Harness h(Harness::Free());
  for (std::uint64_t k = 0; k < 10; ++k) {
    if (k != 3) h.Image(Side::kLeft, k, 0);
    if (k != 6) h.Image(Side::kRight, k, 1 * kMs);
    h.Drain();
  }
  h.Image(Side::kLeft, 10, 0);
  h.Image(Side::kRight, 10, 5 * kMs);  // 5 ms apart: beyond tolerance
  h.Image(Side::kLeft, 11, 0);
  h.Image(Side::kRight, 11, 0);
  h.Drain();
  CHECK(h.pairs.size() == 9);
  for (const auto& p : h.pairs) CHECK(p.left.sequence == p.right.sequence);
  CHECK_FALSE(h.pairs[0].triggered);
  CHECK(h.C().dropped_left == 2);   // right frames 3 and 10 had no left partner
  CHECK(h.C().dropped_right == 2);  // left frames 6 and 10
  CheckAccounting(h);
}

TEST_CASE("sync: free-running partner that never comes is dropped after grace") {
  Harness h(Harness::Free());
  h.Image(Side::kLeft, 0, 0);
  h.sync.Advance(2 * kMs + 10 * kMs + 1);
  CHECK(h.C().dropped_right == 1);
  CheckAccounting(h);
}

TEST_CASE("sync: no allocation while matching") {
  Harness h;
  h.released.reserve(10000);
  h.pairs.reserve(10000);
  swba::alloc_guard::NoAllocScope scope;
  for (std::uint64_t k = 0; k < 5000; ++k) {
    h.Pulse(k);
    if (k % 7 != 0) h.Image(Side::kLeft, k);
    h.Image(Side::kRight, k, 6 * kMs);
    h.sync.Advance(static_cast<std::int64_t>(k) * kPeriod);
    SyncedPair p;
    while (h.sync.PopPair(&p)) {
    }
  }
  REQUIRE_NO_ALLOCATIONS(scope);
}

TEST_CASE("sync: fields left to the rate are derived from the frame period, and the window must fit it") {
  using swba::drivers::kSyncFromRate;
  using swba::drivers::ResolveSyncForRate;
  PairSyncConfig c{swba::hal::TriggerMode::kExternal, kSyncFromRate, kSyncFromRate, kSyncFromRate, kSyncFromRate};
  REQUIRE_OK(ResolveSyncForRate(20.0, &c));
  CHECK(c.min_latency_ns == 5 * kMs);
  CHECK(c.max_latency_ns == 45 * kMs);
  CHECK(c.grace_ns == 40 * kMs);
  CHECK(c.tolerance_ns == 20 * kMs);
  // Given fields are kept; a window as wide as the period is refused and `c` stays as it was.
  PairSyncConfig wide{swba::hal::TriggerMode::kExternal, 0, kPeriod, kSyncFromRate, kSyncFromRate};
  const PairSyncConfig before = wide;
  const swba::Status s = ResolveSyncForRate(20.0, &wide);
  CHECK(s.code() == swba::StatusCode::kInvalidArgument);
  CHECK(std::string(s.key()) == "max_latency_ns");
  CHECK(wide.grace_ns == before.grace_ns);
  // Field order: mode, min_latency, max_latency, tolerance, grace.
  PairSyncConfig narrow{swba::hal::TriggerMode::kExternal, 0, kPeriod - 1, kSyncFromRate, 3 * kMs};
  REQUIRE_OK(ResolveSyncForRate(20.0, &narrow));
  CHECK(narrow.max_latency_ns == kPeriod - 1);
  CHECK(narrow.grace_ns == 3 * kMs);
  // Free-running: the tolerance must stay below half the period; the window is not used.
  PairSyncConfig free{swba::hal::TriggerMode::kFreeRunning, 0, 10 * kPeriod, kPeriod / 2, kSyncFromRate};
  CHECK(std::string(ResolveSyncForRate(20.0, &free).key()) == "tolerance_ns");
  free.tolerance_ns = kPeriod / 2 - 1;
  REQUIRE_OK(ResolveSyncForRate(20.0, &free));
  CHECK(std::string(ResolveSyncForRate(0.0, &free).key()) == "fps");
}
