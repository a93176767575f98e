// The StereoFrame a camera driver hands out for a pair the sync matched: both images from
// the driver's pool (now Held by the application until Release), their metadata and the
// trigger pulse. Shared by every driver that delivers through a FramePool and a PairSync.
#pragma once

#include <cstdint>

#include "drivers/support/frame_pool.hpp"
#include "drivers/sync/pair_sync.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

inline hal::StereoFrame DeliverPair(const SyncedPair& p, const hal::ImageMeta& left_meta,
                                    const hal::ImageMeta& right_meta, std::uint64_t pair_index,
                                    FramePool* pool) noexcept {
  const int l = static_cast<int>(p.left.buffer), r = static_cast<int>(p.right.buffer);
  hal::StereoFrame f;
  f.left = pool->Image(0, l).View();
  f.right = pool->Image(1, r).View();
  f.left_meta = left_meta;
  f.right_meta = right_meta;
  f.triggered = p.triggered;
  f.trigger_sequence = p.pulse.sequence;
  f.trigger_time_ns = p.pulse.time_ns;
  f.pair_index = pair_index;
  f.handle = pool->HandOut(l, r);
  return f;
}

}  // namespace swba::drivers
