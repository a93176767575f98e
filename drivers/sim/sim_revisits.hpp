// Ground-truth revisits of a trajectory: the frames at which the rig is back near a pose it
// held earlier, the events a loop detector should find (and nothing else).
//
// Frame j revisits frame i when j - i >= min_gap_frames, |p_j - p_i| < max_distance_m and
// the rotation between the two left-camera orientations is below max_angle_rad. Near a
// revisit many consecutive earlier frames qualify; the events keep, for every query frame
// j, one match per run of consecutive qualifying frames i (runs split where a frame does
// not qualify): the one nearest in position. A rig that passes the same place on three
// earlier laps has three events at each frame of its fourth. Frames are indices into the
// pose array (the order of the poses: no time stamps needed).
#pragma once

#include <cstddef>
#include <cstdint>

#include "drivers/sim/sim_types.hpp"

namespace swba::drivers {

struct RevisitCriteria {
  double max_distance_m = 0.5;                // [m], > 0
  double max_angle_rad = 0.2617993877991494;  // [rad] (15 degrees), > 0
  std::size_t min_gap_frames = 100;           // >= 1
};

struct RevisitEvent {
  std::uint32_t query_frame = 0;  // the later frame j
  std::uint32_t match_frame = 0;  // the earlier frame i
  double distance_m = 0.0;        // |p_j - p_i| [m]
  double angle_rad = 0.0;         // rotation between the two orientations [rad]
};

struct RevisitResult {
  std::size_t events = 0;        // written to `out` (at most `capacity`)
  std::size_t overflow = 0;      // events found that did not fit
  std::size_t query_frames = 0;  // frames j with at least one event
};

// Every event of `poses[0..n)` in order of query frame, then match frame. O(n^2) pose
// comparisons (a 4,000-frame run: 8 million), no allocation.
RevisitResult FindRevisits(const RigPose* poses, std::size_t n, const RevisitCriteria& criteria,
                           RevisitEvent* out, std::size_t capacity) noexcept;

}  // namespace swba::drivers
