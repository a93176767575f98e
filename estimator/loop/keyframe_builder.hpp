// A LoopKeyframe from what the front-end produced for a frame: its stereo observations
// (rectified uL, vL, uR), the rectified left pyramid's level 1 (BRIEF's input) and the
// rectified model, with the estimator's pose.
#pragma once

#include <cstdint>

#include "common/image_view.hpp"
#include "common/status.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/core/observation.hpp"
#include "estimator/loop/loop_types.hpp"

namespace swba::loop {

// Keeps the stereo observations with a positive disparity and a descriptor (BRIEF's
// pattern inside the image); when more than kMaxLoopPoints qualify, an even subsample in
// the front-end's order (its features come one per grid cell, so the subsample stays
// spread over the image). Bad input (an empty level-1 image, a non-finite pose) is
// refused with a Status; `out` is then left with num_points = 0.
Status BuildLoopKeyframe(const FrameObservations& obs, const ImageView& level1, const StereoPinhole& camera,
                         std::uint64_t id, const SE3& T_wc, LoopKeyframe* out) noexcept;

}  // namespace swba::loop
