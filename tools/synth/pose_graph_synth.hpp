// Synthetic pose graphs with ground truth: keyframes on a circle driven for several laps,
// an odometry chain with noise (so the composed initial guess drifts), and loop edges from
// each node of a later lap to the node at the same place on the first lap (what a loop
// detector would give). Host side: tests and the pose-graph evaluation tool.
#pragma once

#include <cstdint>
#include <vector>

#include "estimator/global/pose_graph.hpp"

namespace swba::synth {

struct PoseGraphConfig {
  std::uint32_t nodes = 200;
  std::uint32_t laps = 3;           // nodes / laps per lap
  double radius_m = 6.0;
  double odometry_sigma_t = 0.01;   // per edge [m]
  double odometry_sigma_r = 0.002;  // per edge [rad]
  double loop_sigma_t = 0.005;      // [m]
  double loop_sigma_r = 0.001;      // [rad]
  std::uint32_t loop_stride = 4;    // a loop edge every this many nodes after the first lap
  bool noise_free = false;          // exact measurements (the initial guess is then perturbed)
  double initial_perturbation = 0.05;  // noise_free: sigma of the initial guess [m, rad]
  std::uint64_t seed = 7;
};

struct PoseGraphEdge {
  std::uint32_t i = 0, j = 0;
  SE3 T_i_j;
  Mat6 information = Mat6::Identity();
  EdgeKind kind = EdgeKind::kOdometry;
};

struct SyntheticPoseGraph {
  std::vector<SE3> truth;    // T_wc
  std::vector<SE3> initial;  // T_wc: the odometry composed from the true first pose
  std::vector<PoseGraphEdge> edges;
};

SyntheticPoseGraph MakePoseGraph(const PoseGraphConfig& cfg);

// Loads nodes and edges into `graph` (Clear first); false with the first error's status.
Status LoadPoseGraph(const SyntheticPoseGraph& s, PoseGraph* graph);

// RMS translation error [m] of the graph's poses against the truth (no alignment: the
// first node is fixed at the true pose).
double PoseGraphAte(const PoseGraph& graph, const std::vector<SE3>& truth);
double PoseAte(const std::vector<SE3>& est, const std::vector<SE3>& truth);

}  // namespace swba::synth
