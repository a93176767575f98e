// Synthetic loop-closure bundle adjustment problems for the multigrid benchmark (host code).
//
// The rig drives laps of a circular corridor (centre line radius 6 m, walls 1.5 m either
// side, as the simulator's corridor loop), keyframes about 0.3 m apart at non-uniform times.
// Wall landmarks belong to one lap and stay visible during the next, so every lap closes a
// loop with the previous one and the tracks stay bounded. The initial poses come from
// visual-odometry-like drift: the true relative motions with noise, chained; the initial
// landmarks are triangulated from their first observation, as a front-end would.
#pragma once

#include <cstdint>
#include <vector>

#include "synthetic_ba.hpp"

namespace swba::mg {

struct LoopConfig {
  int num_keyframes = 200;
  double radius_m = 6.0;            // corridor centre line
  double half_width_m = 1.5;        // centre line to wall
  double spacing_m = 0.3;           // mean distance between keyframes
  double landmarks_per_m = 15.0;    // per lap, along the centre line
  double max_depth_m = 10.0;
  int max_observations = 60;        // per keyframe (nearest first)
  double noise_px = 0.5;
  double step_noise_m = 0.004;      // VO drift per keyframe step (per-axis sigma)
  double step_noise_rad = 0.0015;
  std::uint64_t seed = 7;
};

struct LoopProblem {
  synth::Problem problem;
  std::vector<double> times;  // per keyframe [s]
};

LoopProblem MakeLoopProblem(const LoopConfig& cfg);

}  // namespace swba::mg
