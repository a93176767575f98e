// Playback of a recording in another order: which recorded pair is played at each
// position, with which timestamp, and the image brightness scale.
//
// A recording of P pairs (0-based, in recorded order) is played as follows:
//   selection  s_j = start + j * stride,  j = 0 .. m - 1,  m = floor((P - 1 - start) / stride) + 1
//              (m = 0 when start >= P);
//   forward    s_0, s_1, ..., s_{m-1}                         m frames
//   reverse    s_{m-1}, ..., s_1, s_0                         m frames
//   palindrome s_0, ..., s_{m-1}, s_{m-2}, ..., s_0          2m - 1 frames (the turning frame once)
// So start and stride pick frames of the recording, then the order applies: `start 10,
// reverse` plays the last recorded pair first and pair 10 last.
//
// Timestamps stay strictly increasing in every order, so a motion model sees the real time
// step. Forward keeps the recorded stamps of the selected pairs (their real spacing); reverse
// and palindrome synthesise t_k = t(s_0) + k * stride * interval, with `interval` the
// recording's frame interval (DatasetReplay: the median spacing of consecutive pairs).
// Ground truth follows the recorded pair, not the played stamp (DatasetReplay::RecordedStamp).
//
// The mapping is closed-form: no table, nothing allocated. Everything here is noexcept and
// allocation-free.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "common/status.hpp"

namespace swba::drivers {

enum class PlaybackOrder : std::uint8_t { kForward, kReverse, kPalindrome };

inline const char* PlaybackOrderName(PlaybackOrder o) noexcept {
  switch (o) {
    case PlaybackOrder::kForward: return "forward";
    case PlaybackOrder::kReverse: return "reverse";
    case PlaybackOrder::kPalindrome: return "palindrome";
  }
  return "?";
}

inline constexpr std::uint32_t kMaxPlaybackStride = 1000;
inline constexpr std::uint32_t kMaxPlaybackStart = 1000000;
inline constexpr double kMinPlaybackGain = 0.1;
inline constexpr double kMaxPlaybackGain = 10.0;

struct PlaybackConfig {
  std::uint32_t stride = 1;                      // every stride-th recorded pair (1..kMaxPlaybackStride)
  std::uint32_t start = 0;                       // first recorded pair of the selection (0-based)
  PlaybackOrder order = PlaybackOrder::kForward;
  double gain = 1.0;                             // brightness scale of both images, saturating at 255
                                                 // (kMinPlaybackGain..kMaxPlaybackGain)
  bool identity() const noexcept {
    return stride == 1 && start == 0 && order == PlaybackOrder::kForward && gain == 1.0;
  }
};

// The ranges that do not depend on the recording. The key names the field ("playback.stride").
inline Status ValidatePlayback(const PlaybackConfig& c) noexcept {
  if (c.stride < 1 || c.stride > kMaxPlaybackStride) {
    return Status(StatusCode::kOutOfRange, "stride must be in [1, 1000]", "playback.stride");
  }
  if (c.start > kMaxPlaybackStart) {
    return Status(StatusCode::kOutOfRange, "start must be in [0, 1000000]", "playback.start");
  }
  if (!(c.gain >= kMinPlaybackGain && c.gain <= kMaxPlaybackGain)) {
    return Status(StatusCode::kOutOfRange, "gain must be in [0.1, 10]", "playback.gain");
  }
  if (c.order != PlaybackOrder::kForward && c.order != PlaybackOrder::kReverse &&
      c.order != PlaybackOrder::kPalindrome) {
    return Status(StatusCode::kInvalidArgument, "unknown playback order", "playback.order");
  }
  return Status::Ok();
}

// m: the recorded pairs the selection holds (0 when start >= pairs; stride must be >= 1).
inline std::size_t PlaybackSelected(const PlaybackConfig& c, std::size_t pairs) noexcept {
  if (c.stride == 0 || c.start >= pairs) return 0;
  return (pairs - 1 - c.start) / c.stride + 1;
}

// Frames played for a recording of `pairs` pairs.
inline std::size_t PlaybackLength(const PlaybackConfig& c, std::size_t pairs) noexcept {
  const std::size_t m = PlaybackSelected(c, pairs);
  return c.order == PlaybackOrder::kPalindrome && m > 0 ? 2 * m - 1 : m;
}

// The recorded pair played at position k (k < PlaybackLength(c, pairs)).
inline std::size_t PlaybackSource(const PlaybackConfig& c, std::size_t pairs, std::size_t k) noexcept {
  const std::size_t m = PlaybackSelected(c, pairs);
  std::size_t j = k;
  if (c.order == PlaybackOrder::kReverse) {
    j = m - 1 - k;
  } else if (c.order == PlaybackOrder::kPalindrome && k >= m) {
    j = 2 * (m - 1) - k;
  }
  return static_cast<std::size_t>(c.start) + j * c.stride;
}

// True when the played stamps are synthesised (the order differs from the recording's).
inline bool PlaybackSynthesisesStamps(const PlaybackConfig& c) noexcept {
  return c.order != PlaybackOrder::kForward;
}

// The synthesised stamp of position k: first_ns + k * stride * interval_ns. Callers check
// the range once with PlaybackStampsFit.
inline std::int64_t PlaybackStamp(const PlaybackConfig& c, std::int64_t first_ns, std::int64_t interval_ns,
                                  std::size_t k) noexcept {
  return first_ns + static_cast<std::int64_t>(k) * static_cast<std::int64_t>(c.stride) * interval_ns;
}

// False when the last synthesised stamp of `length` positions would pass max_ns (or the
// interval is not positive): checked without overflowing.
inline bool PlaybackStampsFit(const PlaybackConfig& c, std::int64_t first_ns, std::int64_t interval_ns,
                              std::size_t length, std::int64_t max_ns) noexcept {
  if (interval_ns <= 0 || first_ns > max_ns) return false;
  if (length < 2) return true;
  const double span = static_cast<double>(length - 1) * static_cast<double>(c.stride) * static_cast<double>(interval_ns);
  return span < static_cast<double>(max_ns) - static_cast<double>(first_ns) - 1024.0;
}

// out[v] = min(255, round(v * gain)), rounding halves up.
inline void BuildGainTable(double gain, std::uint8_t out[256]) noexcept {
  for (int v = 0; v < 256; ++v) {
    const double g = std::floor(static_cast<double>(v) * gain + 0.5);
    out[v] = static_cast<std::uint8_t>(g >= 255.0 ? 255.0 : g <= 0.0 ? 0.0 : g);
  }
}

}  // namespace swba::drivers
