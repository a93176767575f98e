// A synthetic stereo feature stream with ground truth: the rig drives loops of a corridor
// (a ring between two cylindrical walls), and every frame reports the noisy (uL, vL, uR)
// of the wall points it sees, with the point id as the track id (a perfect front-end plus
// noise and a few outliers). Host side: tests and benchmarks.
#pragma once

#include <cstdint>
#include <vector>

#include "estimator/core/observation.hpp"
#include "synthetic_ba.hpp"

namespace swba::synth {

struct SequenceConfig {
  int frames = 400;
  double rate_hz = 20.0;
  double speed_mps = 1.0;
  double loop_radius_m = 6.0;      // centre line of the corridor
  double corridor_half_width_m = 1.5;
  int points = 6000;
  int max_features = 200;
  double noise_px = 0.5;
  double outlier_fraction = 0.0;
  double outlier_px = 25.0;
  std::uint64_t seed = 3;
  StereoPinhole camera = Config::DefaultCamera();
};

struct Sequence {
  std::vector<SE3> T_wc;              // ground truth, one per frame
  std::vector<std::int64_t> t_ns;
  std::vector<Vec3> points;
  std::vector<FrameObservations> frames;
};

Sequence MakeSequence(const SequenceConfig& cfg);

// Root-mean-square translation error [m] of estimates against ground truth (no alignment:
// both start at the same pose).
double TranslationRmse(const std::vector<SE3>& est, const std::vector<SE3>& gt);

}  // namespace swba::synth
