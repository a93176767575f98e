#include "pose_graph_synth.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace swba::synth {

namespace {
Mat6 InformationFromSigmas(double st, double sr) {
  Mat6 info = Mat6::Zero();
  for (int k = 0; k < 3; ++k) {
    info(k, k) = 1.0 / (st * st);
    info(k + 3, k + 3) = 1.0 / (sr * sr);
  }
  return info;
}
Vec6 Noise(std::mt19937_64* rng, std::normal_distribution<double>* g, double st, double sr) {
  Vec6 v;
  for (int k = 0; k < 3; ++k) v(k) = st * (*g)(*rng);
  for (int k = 3; k < 6; ++k) v(k) = sr * (*g)(*rng);
  return v;
}
}  // namespace

SyntheticPoseGraph MakePoseGraph(const PoseGraphConfig& cfg) {
  SyntheticPoseGraph s;
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  const std::uint32_t n = cfg.nodes;
  const std::uint32_t per_lap = std::max<std::uint32_t>(3, n / std::max<std::uint32_t>(1, cfg.laps));
  constexpr double kPi = 3.14159265358979323846;
  for (std::uint32_t k = 0; k < n; ++k) {
    // On the circle, looking along the tangent (camera z forward, y down), with a gentle
    // height wave so that the graph is not planar.
    const double a = 2.0 * kPi * static_cast<double>(k) / static_cast<double>(per_lap);
    const Vec3 p(cfg.radius_m * std::cos(a), cfg.radius_m * std::sin(a), 0.3 * std::sin(3.0 * a));
    const Vec3 z(-std::sin(a), std::cos(a), 0.0), y(0.0, 0.0, -1.0);
    Mat3 R;
    R.col(0) = y.cross(z);
    R.col(1) = y;
    R.col(2) = z;
    s.truth.emplace_back(SO3::FromMatrix(R), p);
  }
  const Mat6 odo_info = InformationFromSigmas(cfg.odometry_sigma_t, cfg.odometry_sigma_r);
  const Mat6 loop_info = InformationFromSigmas(cfg.loop_sigma_t, cfg.loop_sigma_r);
  s.initial.push_back(s.truth[0]);
  for (std::uint32_t k = 1; k < n; ++k) {
    PoseGraphEdge e;
    e.i = k - 1;
    e.j = k;
    const SE3 true_rel = s.truth[k - 1].Inverse() * s.truth[k];
    e.T_i_j = cfg.noise_free ? true_rel
                             : true_rel * SE3::Exp(Noise(&rng, &gauss, cfg.odometry_sigma_t, cfg.odometry_sigma_r));
    e.information = odo_info;
    s.edges.push_back(e);
    s.initial.push_back(s.initial.back() * e.T_i_j);
  }
  if (cfg.noise_free) {
    for (std::uint32_t k = 1; k < n; ++k) {
      s.initial[k] = s.truth[k] * SE3::Exp(Noise(&rng, &gauss, cfg.initial_perturbation, cfg.initial_perturbation));
    }
  }
  const std::uint32_t stride = std::max<std::uint32_t>(1, cfg.loop_stride);
  for (std::uint32_t k = per_lap; k < n; k += stride) {
    PoseGraphEdge e;
    e.i = k % per_lap;
    e.j = k;
    e.kind = EdgeKind::kLoop;
    const SE3 true_rel = s.truth[e.i].Inverse() * s.truth[k];
    e.T_i_j = cfg.noise_free ? true_rel
                             : true_rel * SE3::Exp(Noise(&rng, &gauss, cfg.loop_sigma_t, cfg.loop_sigma_r));
    e.information = loop_info;
    s.edges.push_back(e);
  }
  return s;
}

Status LoadPoseGraph(const SyntheticPoseGraph& s, PoseGraph* graph) {
  graph->Clear();
  for (const SE3& T : s.initial) SWBA_RETURN_IF_ERROR(graph->AddNode(T));
  for (const PoseGraphEdge& e : s.edges) SWBA_RETURN_IF_ERROR(graph->AddRelative(e.i, e.j, e.T_i_j, e.information, e.kind));
  return Status::Ok();
}

double PoseAte(const std::vector<SE3>& est, const std::vector<SE3>& truth) {
  double s = 0.0;
  const std::size_t n = std::min(est.size(), truth.size());
  for (std::size_t k = 0; k < n; ++k) s += (est[k].translation() - truth[k].translation()).squaredNorm();
  return n > 0 ? std::sqrt(s / static_cast<double>(n)) : 0.0;
}

double PoseGraphAte(const PoseGraph& graph, const std::vector<SE3>& truth) {
  std::vector<SE3> est;
  for (std::uint32_t k = 0; k < graph.num_nodes(); ++k) est.push_back(graph.Pose(k));
  return PoseAte(est, truth);
}

}  // namespace swba::synth
