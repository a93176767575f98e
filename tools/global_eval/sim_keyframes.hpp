// The simulated corridor run of swba_pose_graph_eval: the rig (drivers/sim), the front-end
// and the window as in swba_sim_run, recording every keyframe's last window estimate, its
// true pose, and the odometry edge to its successor with the window's marginal information
// (SlidingWindowEstimator::KeyframeRelativeInformation), taken when the older keyframe is
// about to leave the window (its most refined estimate).
#pragma once

#include <cstdint>
#include <vector>

#include "pose_graph_synth.hpp"

namespace swba::global_eval {

struct SimRunOptions {
  int frames = 3000;
  bool faults = true;       // a light dose, as swba_sim_run
  std::uint64_t seed = 42;  // fault seed
};

struct SimKeyframes {
  std::vector<SE3> estimate;  // T_wc, the window's last estimate of each keyframe
  std::vector<SE3> truth;     // T_wc
  std::vector<synth::PoseGraphEdge> odometry;
  std::uint32_t information_failures = 0;  // pairs whose window marginal was not usable
  int frames = 0;
  double seconds = 0.0;
};

// False (after saying why on stderr) when the rig, front-end or window cannot start.
bool RunSimCorridor(const SimRunOptions& o, SimKeyframes* out);

}  // namespace swba::global_eval
