// The StereoFrame a camera driver hands out for a pair the sync matched: both images from
// the driver's pool (now Held by the application until Release), their metadata and the
// trigger pulse. Shared by every driver that delivers through a FramePool and a PairSync.
//
// Stamps of a triggered pair: with trigger_stamp_offset_ns >= 0 both images are stamped
// pulse.time_ns + trigger_stamp_offset_ns and marked kMidExposure. The pulse is stamped by
// the trigger thread at the rising edge, so with the offset set to the sensor's
// trigger-to-exposure delay plus half its exposure this is the instant the image shows, and
// both images of the pair carry the same one; a V4L2 stamp marks the end of the frame (after
// readout, whose length varies with the driver) and differs between the two sensors. The
// sensor stamps were used for matching before this point. A negative offset keeps them.
#pragma once

#include <cstdint>

#include "drivers/support/frame_pool.hpp"
#include "drivers/sync/pair_sync.hpp"
#include "hal/stereo_camera.hpp"

namespace swba::drivers {

inline hal::StereoFrame DeliverPair(const SyncedPair& p, const hal::ImageMeta& left_meta,
                                    const hal::ImageMeta& right_meta, std::uint64_t pair_index,
                                    FramePool* pool, std::int64_t trigger_stamp_offset_ns = -1) noexcept {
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
  if (p.triggered && trigger_stamp_offset_ns >= 0) {
    const std::int64_t t = p.pulse.time_ns + trigger_stamp_offset_ns;  // |time_ns| <= kMaxTimestampNs: no overflow
    f.left_meta.timestamp_ns = f.right_meta.timestamp_ns = t;
    f.left_meta.marks = f.right_meta.marks = hal::TimestampMarks::kMidExposure;
  }
  f.handle = pool->HandOut(l, r);
  return f;
}

}  // namespace swba::drivers
