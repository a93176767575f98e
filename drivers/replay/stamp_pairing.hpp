// PairByStamp: left and right frames of a recording paired by their timestamps.
//
// Both sides are lists sorted by strictly increasing stamp. A merge walks them once: the
// two fronts pair when |t_left - t_right| <= tolerance; otherwise the older front can
// never pair (every later frame of the other side is later still) and is left unpaired.
// This is the free-running rule of PairSync (drivers/sync), applied to a whole recording
// at once. Frames whose stamp is kNoStamp (a listed file that does not exist) take no part
// and are not counted here: their caller counts them as missing.
// Header-only, no allocation: the callbacks see indices into the caller's lists.
#pragma once

#include <cstddef>
#include <cstdint>

namespace swba::drivers {

inline constexpr std::int64_t kNoStamp = INT64_MIN;

struct StampPairCounts {
  std::uint64_t pairs = 0;
  std::uint64_t unpaired_left = 0;
  std::uint64_t unpaired_right = 0;
};

// left_stamp(i), right_stamp(j): the stamp [ns] or kNoStamp; on_pair(i, j) for each pair,
// in increasing stamp order.
template <typename LeftStamp, typename RightStamp, typename OnPair>
StampPairCounts PairByStamp(std::size_t left_count, std::size_t right_count, std::int64_t tolerance_ns,
                            LeftStamp left_stamp, RightStamp right_stamp, OnPair on_pair) {
  StampPairCounts n;
  std::size_t i = 0, j = 0;
  while (i < left_count || j < right_count) {
    if (i < left_count && left_stamp(i) == kNoStamp) { ++i; continue; }
    if (j < right_count && right_stamp(j) == kNoStamp) { ++j; continue; }
    if (i == left_count) { ++n.unpaired_right; ++j; continue; }
    if (j == right_count) { ++n.unpaired_left; ++i; continue; }
    const std::int64_t dt = left_stamp(i) - right_stamp(j);
    if (dt > tolerance_ns) { ++n.unpaired_right; ++j; continue; }
    if (-dt > tolerance_ns) { ++n.unpaired_left; ++i; continue; }
    on_pair(i, j);
    ++n.pairs;
    ++i;
    ++j;
  }
  return n;
}

}  // namespace swba::drivers
