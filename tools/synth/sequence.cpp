#include "sequence.hpp"

#include <algorithm>
#include <cmath>
#include <random>

namespace swba::synth {

Sequence MakeSequence(const SequenceConfig& cfg) {
  std::mt19937_64 rng(cfg.seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  Sequence s;
  const double pi = 3.14159265358979323846;
  // Wall points: inner and outer cylinder, heights -1 .. 1.5 m (y is down in the camera,
  // world z is up here).
  for (int i = 0; i < cfg.points; ++i) {
    const double ang = 2.0 * pi * uni(rng);
    const bool outer = (i % 2) == 0;
    const double r = cfg.loop_radius_m + (outer ? 1.0 : -1.0) * cfg.corridor_half_width_m;
    s.points.emplace_back(r * std::cos(ang), r * std::sin(ang), -1.0 + 2.5 * uni(rng));
  }
  const StereoPinhole& cam = cfg.camera;
  for (int f = 0; f < cfg.frames; ++f) {
    const double t = f / cfg.rate_hz;
    const double ang = cfg.speed_mps * t / cfg.loop_radius_m;
    // Camera on the centre line looking along the tangent, slight bobbing and yaw wobble.
    const Vec3 c(cfg.loop_radius_m * std::cos(ang), cfg.loop_radius_m * std::sin(ang),
                 0.2 + 0.03 * std::sin(2.0 * t));
    const Vec3 fwd(-std::sin(ang), std::cos(ang), 0.0);
    const Vec3 up(0.0, 0.0, 1.0);
    Vec3 z = fwd;
    const double wob = 0.1 * std::sin(0.7 * t);
    z = std::cos(wob) * fwd + std::sin(wob) * fwd.cross(up);
    const Vec3 x = z.cross(-up).normalized();  // camera x right
    const Vec3 y = z.cross(x);                  // camera y down
    Mat3 R_wc;
    R_wc.col(0) = x;
    R_wc.col(1) = y;
    R_wc.col(2) = z;
    const SE3 T_wc(SO3::FromMatrix(R_wc), c);
    s.T_wc.push_back(T_wc);
    s.t_ns.push_back(static_cast<std::int64_t>(std::llround(t * 1e9)));
    FrameObservations fo;
    fo.timestamp_ns = s.t_ns.back();
    fo.frame_index = static_cast<std::uint64_t>(f);
    const SE3 T_cw = T_wc.Inverse();
    // Visible points, nearest first (a front-end keeps the best-textured; this keeps it simple).
    std::vector<std::pair<double, int>> vis;
    for (int i = 0; i < cfg.points; ++i) {
      const Vec3 p = T_cw * s.points[static_cast<std::size_t>(i)];
      if (p.z() < 0.3 || p.z() > 20.0) continue;
      Vec3 uvu;
      if (!cam.Project(p, &uvu).ok()) continue;
      if (!cam.InImage(uvu.x(), uvu.y(), 2.0) || !cam.InImage(uvu.z(), uvu.y(), 2.0)) continue;
      vis.emplace_back(p.z(), i);
    }
    std::sort(vis.begin(), vis.end());
    for (const auto& v : vis) {
      if (static_cast<int>(fo.observations.size()) >= cfg.max_features) break;
      const Vec3 p = T_cw * s.points[static_cast<std::size_t>(v.second)];
      Vec3 uvu;
      (void)cam.Project(p, &uvu);
      StereoObservation o;
      o.track_id = static_cast<std::uint32_t>(v.second);
      o.u_left = uvu.x() + cfg.noise_px * gauss(rng);
      o.v_left = uvu.y() + cfg.noise_px * gauss(rng);
      o.u_right = uvu.z() + cfg.noise_px * gauss(rng);
      if (uni(rng) < cfg.outlier_fraction) {
        o.u_left += cfg.outlier_px;
        o.u_right += cfg.outlier_px;
      }
      (void)fo.observations.push_back(o);
    }
    s.frames.push_back(fo);
  }
  return s;
}

double TranslationRmse(const std::vector<SE3>& est, const std::vector<SE3>& gt) {
  double sum = 0.0;
  const std::size_t n = std::min(est.size(), gt.size());
  for (std::size_t i = 0; i < n; ++i) sum += (est[i].translation() - gt[i].translation()).squaredNorm();
  return n > 0 ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

}  // namespace swba::synth
