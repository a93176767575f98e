// The simulated corridor run of swba_pose_graph_eval: the rig (drivers/sim), the front-end
// and the window as in swba_sim_run, recording every keyframe's last window estimate, its
// true pose, and the odometry edge to its successor with the window's marginal information
// (SlidingWindowEstimator::KeyframeRelativeInformation), taken when the older keyframe is
// about to leave the window (its most refined estimate). With detect_loops, every keyframe
// is also queried against the loop detector (estimator/loop) as it is made, then inserted,
// as swba_loop_eval does; each accepted loop is kept with the relative pose and the
// information the verification measured.
#pragma once

#include <cstdint>
#include <vector>

#include "drivers/sim/sim_world.hpp"
#include "estimator/loop/loop_types.hpp"
#include "pose_graph_synth.hpp"

namespace swba::global_eval {

struct SimRunOptions {
  drivers::SimScenario scenario = drivers::SimScenario::kCorridorLoop;
  int frames = 3000;        // 0: the scenario's nominal length at 20 Hz
  bool detect_loops = false;
  loop::LoopConfig loop;
  bool faults = true;       // a light dose, as swba_sim_run
  std::uint64_t seed = 42;  // fault seed
};

struct SimKeyframes {
  std::vector<SE3> estimate;  // T_wc, the window's last estimate of each keyframe
  std::vector<SE3> truth;     // T_wc
  std::vector<synth::PoseGraphEdge> odometry;
  // Accepted loops: i = match, j = query, T_i_j = T_match_query, information from the fit.
  std::vector<synth::PoseGraphEdge> detected;
  std::vector<int> detected_inliers;
  std::uint32_t information_failures = 0;  // pairs whose window marginal was not usable
  int frames = 0;
  double seconds = 0.0;
  double detect_seconds = 0.0;  // in BuildLoopKeyframe, Detect and Insert
};

// False (after saying why on stderr) when the rig, front-end or window cannot start.
bool RunSimScenario(const SimRunOptions& o, SimKeyframes* out);

}  // namespace swba::global_eval
