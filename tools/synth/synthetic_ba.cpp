#include "synthetic_ba.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

namespace swba::synth {

BaProblem Problem::View() {
  BaProblem v;
  v.poses = poses.data();
  v.pose_fixed = fixed.data();
  v.num_poses = static_cast<std::uint32_t>(poses.size());
  v.landmarks = landmarks.data();
  v.num_landmarks = static_cast<std::uint32_t>(landmarks.size());
  v.observations = observations.data();
  v.num_observations = static_cast<std::uint32_t>(observations.size());
  v.landmark_begin = landmark_begin.data();
  v.relative = relative.data();
  v.num_relative = static_cast<std::uint32_t>(relative.size());
  v.camera = camera;
  return v;
}

Problem Make(const Config& cfg) {
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const StereoPinhole& cam = cfg.camera;
  Problem p;
  p.camera = cam;
  // Trajectory: forward along z with a gentle lateral sway and yaw (T_wc), as a walking rig.
  for (int i = 0; i < cfg.num_poses; ++i) {
    const double s = i * cfg.spacing_m;
    const Vec3 t_wc(0.3 * std::sin(0.25 * s), 0.05 * std::sin(0.6 * s), s);
    const SO3 R_wc = SO3::Exp(Vec3(0.02 * std::sin(0.4 * s), 0.1 * std::sin(0.2 * s), 0.01 * s));
    p.poses_gt.push_back(SE3(R_wc, t_wc).Inverse());
  }
  p.poses = p.poses_gt;
  p.fixed.assign(p.poses.size(), 0);
  p.fixed[0] = 1;
  for (std::size_t i = 1; i < p.poses.size(); ++i) {
    Vec6 d;
    for (int k = 0; k < 3; ++k) d(k) = cfg.pose_noise_m * gauss(rng);
    for (int k = 3; k < 6; ++k) d(k) = cfg.pose_noise_rad * gauss(rng);
    p.poses[i] = SE3::Exp(d) * p.poses_gt[i];
  }
  // Landmarks with tracks over consecutive poses.
  const int max_track = std::min(cfg.max_track, cfg.num_poses);
  const int min_track = std::min(cfg.min_track, max_track);
  int attempts = 0;
  while (static_cast<int>(p.landmarks_gt.size()) < cfg.num_landmarks && attempts < 100 * cfg.num_landmarks) {
    ++attempts;
    const int len = min_track + static_cast<int>(uni(rng) * (max_track - min_track + 1 - 1e-9));
    const int start = static_cast<int>(uni(rng) * (cfg.num_poses - len + 1 - 1e-9));
    const int mid = start + len / 2;
    const double z = cfg.min_depth_m + uni(rng) * (cfg.max_depth_m - cfg.min_depth_m);
    const double u = 20.0 + uni(rng) * (cam.width - 40.0);
    const double v = 20.0 + uni(rng) * (cam.height - 40.0);
    const Vec3 p_c((u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z);
    const Vec3 X = p.poses_gt[static_cast<std::size_t>(mid)].Inverse() * p_c;
    std::vector<BaObservation> obs;
    for (int i = start; i < start + len; ++i) {
      Vec3 uvu;
      if (!cam.Project(p.poses_gt[static_cast<std::size_t>(i)] * X, &uvu).ok()) continue;
      if (!cam.InImage(uvu.x(), uvu.y(), 1.0) || !cam.InImage(uvu.z(), uvu.y(), 1.0)) continue;
      BaObservation o;
      o.pose = static_cast<std::uint32_t>(i);
      o.landmark = static_cast<std::uint32_t>(p.landmarks_gt.size());
      o.z = uvu + cfg.noise_px * Vec3(gauss(rng), gauss(rng), gauss(rng));
      o.stereo = true;
      obs.push_back(o);
    }
    if (static_cast<int>(obs.size()) < std::max(2, min_track - 1)) continue;
    // Initialise from the first observation by stereo triangulation (before outliers).
    Vec3 p0;
    if (!cam.Triangulate(obs[0].z, &p0).ok() || p0.z() > 100.0) continue;
    for (auto& o : obs) {
      if (uni(rng) < cfg.outlier_fraction) {
        const double ang = 2.0 * 3.14159265358979 * uni(rng);
        const double mag = cfg.outlier_min_px + uni(rng) * (cfg.outlier_max_px - cfg.outlier_min_px);
        o.z.x() += mag * std::cos(ang);
        o.z.y() += mag * std::sin(ang);
        o.z.z() += mag * std::cos(ang);
        ++p.outliers;
      }
    }
    p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
    p.observations.insert(p.observations.end(), obs.begin(), obs.end());
    p.landmarks_gt.push_back(X);
    p.landmarks.push_back(p.poses[obs[0].pose].Inverse() * p0);
  }
  p.landmark_begin.push_back(static_cast<std::uint32_t>(p.observations.size()));
  return p;
}

bool WriteGtsam(const Problem& p, const std::string& prefix) {
  std::FILE* fc = std::fopen((prefix + "_calibration.txt").c_str(), "w");
  std::FILE* fp = std::fopen((prefix + "_camera_poses.txt").c_str(), "w");
  std::FILE* ff = std::fopen((prefix + "_stereo_factors.txt").c_str(), "w");
  if (!fc || !fp || !ff) {
    if (fc) std::fclose(fc);
    if (fp) std::fclose(fp);
    if (ff) std::fclose(ff);
    return false;
  }
  std::fprintf(fc, "%.17g %.17g 0 %.17g %.17g %.17g\n", p.camera.fx, p.camera.fy, p.camera.cx,
               p.camera.cy, p.camera.baseline);
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    const Mat4 m = p.poses[i].Inverse().Matrix();
    std::fprintf(fp, "%zu", i + 1);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) std::fprintf(fp, " %.17g", m(r, c));
    std::fprintf(fp, "\n");
  }
  for (const BaObservation& o : p.observations) {
    const Vec3 X = p.poses[o.pose] * p.landmarks[o.landmark];
    std::fprintf(ff, "%u %u %.17g %.17g %.17g %.17g %.17g %.17g\n", o.pose + 1, o.landmark + 1,
                 o.z.x(), o.z.z(), o.z.y(), X.x(), X.y(), X.z());
  }
  std::fclose(fc);
  std::fclose(fp);
  std::fclose(ff);
  return true;
}

}  // namespace swba::synth
