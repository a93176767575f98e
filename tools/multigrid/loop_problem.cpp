#include "loop_problem.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace swba::mg {
namespace {

constexpr double kPi = 3.14159265358979323846;

// T_wc on the circle at arc length s: camera z along the direction of travel, y down.
SE3 PoseOnCircle(double s, double radius) {
  const double th = s / radius;
  const Vec3 pos(radius * std::cos(th), 0.05 * std::sin(0.7 * s), radius * std::sin(th));
  const Vec3 fwd(-std::sin(th), 0.0, std::cos(th));
  const Vec3 down(0.0, 1.0, 0.0);
  Mat3 R;
  R.col(0) = down.cross(fwd);
  R.col(1) = down;
  R.col(2) = fwd;
  return SE3(SO3::FromMatrix(R), pos);
}

}  // namespace

LoopProblem MakeLoopProblem(const LoopConfig& cfg) {
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  LoopProblem out;
  synth::Problem& p = out.problem;
  p.camera = synth::Config::DefaultCamera();
  const double lap = 2.0 * kPi * cfg.radius_m;
  std::vector<double> arc;
  double s = 0.0, t = 0.0;
  for (int i = 0; i < cfg.num_keyframes; ++i) {
    arc.push_back(s);
    out.times.push_back(t);
    const double step = cfg.spacing_m * (0.6 + 0.8 * uni(rng));
    s += step;
    t += step / 1.2;  // 1.2 m/s
    p.poses_gt.push_back(PoseOnCircle(arc.back(), cfg.radius_m).Inverse());
  }
  // Initial poses: chained noisy relative motions (T_wc_i = T_wc_{i-1} Z_i Exp(n_i)).
  p.poses.push_back(p.poses_gt[0]);
  for (int i = 1; i < cfg.num_keyframes; ++i) {
    const std::size_t u = static_cast<std::size_t>(i);
    const SE3 rel = p.poses_gt[u - 1] * p.poses_gt[u].Inverse();  // T_{c(i-1) c(i)}
    Vec6 n;
    for (int k = 0; k < 3; ++k) n(k) = cfg.step_noise_m * gauss(rng);
    for (int k = 3; k < 6; ++k) n(k) = cfg.step_noise_rad * gauss(rng);
    p.poses.push_back((p.poses.back().Inverse() * rel * SE3::Exp(n)).Inverse());
  }
  p.fixed.assign(p.poses.size(), 0);
  p.fixed[0] = 1;
  // Landmarks of lap e on both walls, visible in laps e and e + 1.
  const int laps = static_cast<int>(std::ceil((s + 1e-9) / lap));
  const int per_lap = static_cast<int>(cfg.landmarks_per_m * lap);
  struct Lm { Vec3 X; int lap; double th; };
  std::vector<Lm> lms;
  for (int e = 0; e < laps; ++e) {
    for (int m = 0; m < per_lap; ++m) {
      const double th = 2.0 * kPi * uni(rng);
      const double r = cfg.radius_m + (uni(rng) < 0.5 ? -1.0 : 1.0) * cfg.half_width_m;
      lms.push_back({Vec3(r * std::cos(th), -1.0 + 2.0 * uni(rng), r * std::sin(th)), e, th});
    }
  }
  std::vector<std::vector<BaObservation>> tracks(lms.size());
  for (int i = 0; i < cfg.num_keyframes; ++i) {
    const int e = static_cast<int>(arc[static_cast<std::size_t>(i)] / lap);
    std::vector<std::pair<double, std::uint32_t>> seen;
    for (std::uint32_t j = 0; j < lms.size(); ++j) {
      if (lms[j].lap != e && lms[j].lap != e - 1) continue;
      const Vec3 pc = p.poses_gt[static_cast<std::size_t>(i)] * lms[j].X;
      if (pc.z() < 0.5 || pc.z() > cfg.max_depth_m) continue;
      Vec3 uvu;
      if (!p.camera.Project(pc, &uvu).ok()) continue;
      if (!p.camera.InImage(uvu.x(), uvu.y(), 2.0) || !p.camera.InImage(uvu.z(), uvu.y(), 2.0)) continue;
      seen.emplace_back(pc.z(), j);
    }
    std::sort(seen.begin(), seen.end());
    if (seen.size() > static_cast<std::size_t>(cfg.max_observations)) seen.resize(static_cast<std::size_t>(cfg.max_observations));
    for (const auto& sj : seen) {
      BaObservation o;
      o.pose = static_cast<std::uint32_t>(i);
      Vec3 uvu;
      (void)p.camera.Project(p.poses_gt[static_cast<std::size_t>(i)] * lms[sj.second].X, &uvu);
      o.z = uvu + cfg.noise_px * Vec3(gauss(rng), gauss(rng), gauss(rng));
      tracks[sj.second].push_back(o);
    }
  }
  for (std::size_t j = 0; j < lms.size(); ++j) {
    if (tracks[j].size() < 2) continue;
    Vec3 p0;
    if (!p.camera.Triangulate(tracks[j][0].z, &p0).ok() || p0.z() > 60.0) continue;
    const std::uint32_t id = static_cast<std::uint32_t>(p.landmarks.size());
    p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
    for (BaObservation& o : tracks[j]) {
      o.landmark = id;
      p.observations.push_back(o);
    }
    p.landmarks_gt.push_back(lms[j].X);
    p.landmarks.push_back(p.poses[tracks[j][0].pose].Inverse() * p0);
  }
  p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
  return out;
}

}  // namespace swba::mg
