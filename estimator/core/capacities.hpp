// Compile-time capacities of the estimator layer (the board configuration).
// Offline tools may size their own instances from the problem; the board uses these.
#pragma once

#include <cstddef>

namespace swba {

constexpr std::size_t kMaxKeyframes = 10;     // poses in the sliding window
constexpr std::size_t kMaxLandmarks = 1024;   // landmark pool
constexpr std::size_t kMaxFeatures = 300;     // features (observations) per frame

}  // namespace swba
