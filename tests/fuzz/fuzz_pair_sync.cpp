// Fuzz target: stereo pair synchronisation (drivers/sync/pair_sync) fed arbitrary event
// sequences. Input: 5 configuration bytes (mode; latency window, tolerance and grace in
// 50 us / 200 us steps), then events of 4 bytes [op, delta lo, delta hi, extra]:
//   0 pulse    (time += delta us; sequence += 1, or a gap / a repeat by `extra`)
//   1/2 left/right image (stamp = newest pulse + signed delta us; sequence by `extra`)
//   3 advance  (now += delta us)      4 pop a pair      5 reset
//   6 a left/right image and 7 a pulse with a raw 64-bit stamp from the next 8 bytes (any value)
// Invariants: the bounded queues never exceed their capacity (pending pulses, ready pairs,
// frames held); every frame pushed comes back exactly once, either in a popped pair or
// through the release callback, on its own side; every released frame is counted in exactly
// one counter; popped pairs are ordered (pulses, stamps and sequences increase) and within
// the trigger window (triggered) or the tolerance (free-running); a reset releases everything.
#include <vector>

#include "drivers/sync/pair_sync.hpp"
#include "fuzz_util.hpp"

namespace {

using swba::drivers::PairSync;
using swba::drivers::Side;

enum class Held : std::uint8_t { kWithSync, kReleased, kPopped };

struct Tracker {
  std::vector<Held> state;  // by buffer id (low 31 bits); bit 31 = right side
  std::size_t held = 0, released = 0;
};

void OnRelease(void* context, Side side, std::uint32_t buffer) noexcept {
  Tracker& t = *static_cast<Tracker*>(context);
  const std::uint32_t id = buffer & 0x7fffffffu;
  FUZZ_CHECK(id < t.state.size(), "released unknown buffer %u", buffer);
  FUZZ_CHECK(((buffer >> 31) != 0) == (side == Side::kRight), "buffer %u released on the wrong side", buffer);
  FUZZ_CHECK(t.state[id] == Held::kWithSync, "buffer %u released twice or after being popped", buffer);
  t.state[id] = Held::kReleased;
  --t.held;
  ++t.released;
}

// a - b in [lo, hi], without overflow.
bool DiffIn(std::int64_t a, std::int64_t b, std::int64_t lo, std::int64_t hi) {
  std::int64_t d = 0;
  if (__builtin_sub_overflow(a, b, &d)) return false;
  return d >= lo && d <= hi;
}

std::int64_t Raw64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return static_cast<std::int64_t>(v);
}

std::int64_t Add(std::int64_t a, std::int64_t b) {
  std::int64_t r = 0;
  return __builtin_add_overflow(a, b, &r) ? a : r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 5) return 0;
  swba::drivers::PairSyncConfig config;
  config.mode = (data[0] & 1u) != 0 ? swba::hal::TriggerMode::kFreeRunning : swba::hal::TriggerMode::kExternal;
  config.min_latency_ns = static_cast<std::int64_t>(data[1]) * 50000;
  config.max_latency_ns = config.min_latency_ns + static_cast<std::int64_t>(data[2]) * 50000;
  config.tolerance_ns = 1 + static_cast<std::int64_t>(data[3]) * 50000;
  config.grace_ns = static_cast<std::int64_t>(data[4]) * 200000;
  const bool triggered = config.mode == swba::hal::TriggerMode::kExternal;

  Tracker t;
  PairSync sync;
  FUZZ_CHECK(sync.Configure(config, &OnRelease, &t).ok(), "a valid config was refused");

  std::int64_t now = 1000000000, pulse_time = now;
  std::uint64_t pulse_seq = 0, seq[2] = {0, 0};
  std::uint64_t pushed[2] = {0, 0}, popped = 0;
  bool have_popped = false;
  swba::drivers::SyncedPair last{};
  std::size_t pos = 5;
  constexpr std::size_t kMaxHeld = 2 * (PairSync::kMaxPendingPulses + PairSync::kMaxWaitingImages +
                                        PairSync::kMaxReadyPairs);
  auto push_image = [&](Side side, std::int64_t stamp, std::uint64_t sequence) {
    const std::uint32_t id = static_cast<std::uint32_t>(t.state.size());
    FUZZ_CHECK(id < 0x7fffffffu, "too many buffers");
    t.state.push_back(Held::kWithSync);
    ++t.held;
    ++pushed[side == Side::kLeft ? 0 : 1];
    swba::drivers::SyncImage image;
    image.sequence = sequence;
    image.timestamp_ns = stamp;
    image.buffer = id | (side == Side::kRight ? 0x80000000u : 0u);
    sync.PushImage(side, image);
  };
  while (pos + 4 <= size) {
    const std::uint8_t op = data[pos] % 8;
    const std::int64_t delta = data[pos + 1] | (data[pos + 2] << 8);
    const std::uint8_t extra = data[pos + 3];
    pos += 4;
    switch (op) {
      case 0: {
        pulse_time = Add(pulse_time, delta * 1000);
        if (extra == 0xff) {
          // a repeated record
        } else {
          pulse_seq += 1 + ((extra & 3u) == 3u ? (extra >> 2) : 0u);
        }
        sync.PushPulse(swba::hal::TriggerPulse{pulse_seq, pulse_time});
        break;
      }
      case 1:
      case 2: {
        const int k = op - 1;
        if (extra != 0xff) seq[k] += 1 + ((extra & 7u) == 7u ? (extra >> 3) : 0u);
        push_image(k == 0 ? Side::kLeft : Side::kRight, Add(pulse_time, (delta - 32768) * 1000), seq[k]);
        break;
      }
      case 3:
        now = Add(now, delta * 1000);
        sync.Advance(now);
        break;
      case 4: {
        swba::drivers::SyncedPair p;
        if (!sync.PopPair(&p)) break;
        for (const swba::drivers::SyncImage* im : {&p.left, &p.right}) {
          const std::uint32_t id = im->buffer & 0x7fffffffu;
          FUZZ_CHECK(id < t.state.size() && t.state[id] == Held::kWithSync, "popped buffer %u not held", im->buffer);
          t.state[id] = Held::kPopped;
          --t.held;
        }
        FUZZ_CHECK((p.left.buffer >> 31) == 0 && (p.right.buffer >> 31) == 1, "pair sides swapped");
        FUZZ_CHECK(p.triggered == triggered, "triggered flag");
        if (triggered) {
          FUZZ_CHECK(DiffIn(p.left.timestamp_ns, p.pulse.time_ns, config.min_latency_ns, config.max_latency_ns) &&
                         DiffIn(p.right.timestamp_ns, p.pulse.time_ns, config.min_latency_ns, config.max_latency_ns),
                     "pair outside the trigger window: pulse %lld, left %lld, right %lld",
                     static_cast<long long>(p.pulse.time_ns), static_cast<long long>(p.left.timestamp_ns),
                     static_cast<long long>(p.right.timestamp_ns));
        } else {
          FUZZ_CHECK(swba::fuzz::Within(p.left.timestamp_ns, p.right.timestamp_ns, config.tolerance_ns),
                     "free-running pair beyond the tolerance");
        }
        if (have_popped) {
          FUZZ_CHECK(p.pulse.sequence > last.pulse.sequence, "pairs out of order (pulse sequence)");
          if (triggered) FUZZ_CHECK(p.pulse.time_ns > last.pulse.time_ns, "pairs out of order (pulse time)");
          FUZZ_CHECK(p.left.timestamp_ns > last.left.timestamp_ns && p.right.timestamp_ns > last.right.timestamp_ns,
                     "pair stamps do not increase");
          FUZZ_CHECK(p.left.sequence > last.left.sequence && p.right.sequence > last.right.sequence,
                     "pair sequences do not increase");
        }
        last = p;
        have_popped = true;
        ++popped;
        break;
      }
      case 5:
        sync.Reset();
        FUZZ_CHECK(t.held == 0, "%zu frames still held after a reset", t.held);
        have_popped = false;  // sequences start again after a restart
        break;
      case 6:
      case 7: {
        if (pos + 8 > size) {
          pos = size;
          break;
        }
        const std::int64_t raw = Raw64(data + pos);
        pos += 8;
        if (op == 7) {
          pulse_seq += 1;
          pulse_time = raw;
          sync.PushPulse(swba::hal::TriggerPulse{pulse_seq, raw});
        } else {
          const int k = extra & 1u;
          seq[k] += 1;
          push_image(k == 0 ? Side::kLeft : Side::kRight, raw, seq[k]);
        }
        break;
      }
    }
    FUZZ_CHECK(sync.PendingPulses() <= PairSync::kMaxPendingPulses, "pending pulses %zu", sync.PendingPulses());
    FUZZ_CHECK(sync.ReadyPairs() <= PairSync::kMaxReadyPairs, "ready pairs %zu", sync.ReadyPairs());
    FUZZ_CHECK(t.held <= kMaxHeld, "%zu frames held (bound %zu)", t.held, kMaxHeld);
  }
  sync.Reset();
  FUZZ_CHECK(t.held == 0, "%zu frames still held after the final reset", t.held);
  const swba::hal::SyncCounters& c = sync.Counters();
  FUZZ_CHECK(c.left.frames == pushed[0] && c.right.frames == pushed[1], "frame counters");
  FUZZ_CHECK(t.released + 2 * popped == pushed[0] + pushed[1], "frames lost: %zu released + 2 x %llu popped",
             t.released, static_cast<unsigned long long>(popped));
  std::uint64_t counted = c.dropped_left + c.dropped_right + c.flushed_frames + 2 * c.output_overflow;
  for (const swba::hal::SideSyncCounters* s : {&c.left, &c.right}) {
    counted += s->unmatched + s->duplicated + s->out_of_order + s->late + s->queue_overflow;
  }
  FUZZ_CHECK(counted == t.released, "%llu releases counted, %zu released", static_cast<unsigned long long>(counted),
             t.released);
  swba::fuzz::Note("%s: %llu + %llu frames, %llu pairs popped, %zu released", triggered ? "triggered" : "free-running",
                   static_cast<unsigned long long>(pushed[0]), static_cast<unsigned long long>(pushed[1]),
                   static_cast<unsigned long long>(popped), t.released);
  FUZZ_CHECK(popped + c.output_overflow <= c.pairs, "more pairs popped than produced");
  return 0;
}
