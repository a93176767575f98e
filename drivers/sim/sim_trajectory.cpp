// SimWorld's scenario trajectories: the true left-camera pose at any time (PoseAt) and the
// nominal length of each scenario (DurationS). Every trajectory is a closed-form function of
// time (smooth sines, half-cosine ramps for the turns, tilts and spins), so a pose is
// exact at any stamp, also between frames and after a kidnapping's jump in time. The
// corridor loop's lap (LoopPoint, LoopPose) is shared with the hallway figure-eight, whose
// path is in sim_hallway.cpp.
#include <cmath>

#include "drivers/sim/sim_world.hpp"
#include "drivers/sim/sim_world_internal.hpp"

namespace swba::drivers {
namespace sim_detail {

Eigen::Quaterniond Orientation(double heading, double pitch, double roll, double extra_yaw) noexcept {
  Eigen::Matrix3d base;
  base.col(0) = Eigen::Vector3d(std::sin(heading), -std::cos(heading), 0.0);  // x right
  base.col(1) = Eigen::Vector3d(0.0, 0.0, -1.0);                              // y down
  base.col(2) = Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);   // z forward
  const Eigen::Matrix3d r = base * Eigen::AngleAxisd(extra_yaw, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                            Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                            Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Eigen::Quaterniond(r).normalized();
}

double LoopPerimeter() noexcept {
  return 2.0 * (kLoopLength + kLoopWidth) - 8.0 * kLoopRadius + 2.0 * kPi * kLoopRadius;
}

void LoopPoint(double s, Eigen::Vector2d* p, double* heading) noexcept {
  const Eigen::Vector2d corner[4] = {{0.0, 0.0}, {kLoopLength, 0.0}, {kLoopLength, kLoopWidth}, {0.0, kLoopWidth}};
  const Eigen::Vector2d dir[4] = {{1.0, 0.0}, {0.0, 1.0}, {-1.0, 0.0}, {0.0, -1.0}};
  const double side[4] = {kLoopLength, kLoopWidth, kLoopLength, kLoopWidth};
  s = std::fmod(s, LoopPerimeter());
  if (s < 0) s += LoopPerimeter();
  const double r = kLoopRadius;
  for (int i = 0; i < 4; ++i) {
    const double straight = side[i] - 2.0 * r;
    const double psi = kPi / 2.0 * i;
    if (s <= straight) {
      *p = corner[i] + r * dir[i] + s * dir[i];
      *heading = psi;
      return;
    }
    s -= straight;
    const double arc = kPi / 2.0 * r;
    if (s <= arc || i == 3) {
      const int j = (i + 1) % 4;
      const Eigen::Vector2d centre = corner[j] - r * dir[i] + r * dir[j];
      const double h = psi + std::fmin(s, arc) / r;
      *p = centre + r * Eigen::Vector2d(std::cos(h - kPi / 2.0), std::sin(h - kPi / 2.0));
      *heading = h;
      return;
    }
    s -= arc;
  }
}

RigPose LoopPose(const Eigen::Vector2d& p, double heading, double t) noexcept {
  const double w = 2.0 * kPi;
  RigPose pose;
  pose.position_w = Eigen::Vector3d(p.x(), p.y(), 1.2 + 0.02 * std::sin(w * 0.9 * t));
  pose.rotation_wc = Orientation(heading, 0.035 * std::sin(w * 0.5 * t), 0.02 * std::sin(w * 0.3 * t),
                                 0.05 * std::sin(w * 0.23 * t));
  return pose;
}

}  // namespace sim_detail

using sim_detail::kLoopSpeed;
using sim_detail::kPi;
using sim_detail::LoopPerimeter;
using sim_detail::LoopPoint;
using sim_detail::Orientation;

double SimWorld::DurationS() const noexcept {
  switch (scenario_) {
    case SimScenario::kCorridorLoop: return 3.0 * LoopPerimeter() / kLoopSpeed;
    case SimScenario::kOutdoorDrive: return 60.0;
    case SimScenario::kAggressiveRotation: return 30.0;
    case SimScenario::kPureRotation: return 30.0;
    case SimScenario::kTextureless: return 55.0;
    case SimScenario::kStandingStill: return 90.0;
    case SimScenario::kLeaveView: return 16.0;
    case SimScenario::kSpin180: return 14.0;
    case SimScenario::kTextureRich: return 55.0;
    case SimScenario::kHallway: return sim_detail::HallwayTourLength() / kLoopSpeed;
  }
  return 0.0;
}

RigPose SimWorld::PoseAt(double t) const noexcept {
  RigPose pose;
  const double w = 2.0 * kPi;
  switch (scenario_) {
    case SimScenario::kCorridorLoop: {
      Eigen::Vector2d p;
      double heading = 0.0;
      LoopPoint(kLoopSpeed * t, &p, &heading);
      pose = sim_detail::LoopPose(p, heading, t);
      break;
    }
    case SimScenario::kHallway: pose = sim_detail::HallwayPoseAt(t); break;
    case SimScenario::kOutdoorDrive: {
      const double x = 6.0 * t;
      const double y = 3.0 * std::sin(x / 50.0);
      const double heading = std::atan(3.0 / 50.0 * std::cos(x / 50.0));
      pose.position_w = Eigen::Vector3d(x, y, 1.5 + 0.03 * std::sin(w * 1.3 * t));
      pose.rotation_wc = Orientation(heading, 0.01 * std::sin(w * 0.7 * t), 0.01 * std::sin(w * 0.4 * t), 0.0);
      break;
    }
    case SimScenario::kAggressiveRotation: {
      pose.position_w = Eigen::Vector3d(0.8 * std::cos(0.3 * t), 0.8 * std::sin(0.3 * t),
                                        1.5 + 0.1 * std::sin(0.7 * t));
      pose.rotation_wc = Orientation(0.3 * t + 1.0 * std::sin(w * 0.45 * t), 0.35 * std::sin(w * 0.6 * t),
                                     0.25 * std::sin(w * 0.5 * t), 0.0);
      break;
    }
    case SimScenario::kPureRotation: {
      pose.position_w = Eigen::Vector3d(0.0, 0.0, 1.5);
      pose.rotation_wc = Orientation(1.2 * std::sin(w * 0.08 * t), 0.2 * std::sin(w * 0.13 * t), 0.0, 0.0);
      break;
    }
    case SimScenario::kTextureless: {
      // Looking down the corridor, the textured far end stays in view from anywhere in the
      // blank stretch (measured: 195 of 200 frames deep inside it tracked good on it), so
      // there the rig turns to face the blank side wall 1 m away: from x = 22 m to 24 m
      // the view yaws 90 degrees left (half-cosine, peak 0.79 rad/s), stays on the wall
      // until x = 36 m and turns back by x = 38 m. In between nothing textured is in view.
      const double x = 1.5 + 1.0 * t;
      double yaw = 0.0;
      if (x >= 22.0 && x < 24.0) yaw = kPi / 4.0 * (1.0 - std::cos(kPi * (x - 22.0) / 2.0));
      else if (x >= 24.0 && x < 36.0) yaw = kPi / 2.0;
      else if (x >= 36.0 && x < 38.0) yaw = kPi / 4.0 * (1.0 + std::cos(kPi * (x - 36.0) / 2.0));
      pose.position_w = Eigen::Vector3d(x, 0.1 * std::sin(0.3 * t), 1.2);
      pose.rotation_wc = Orientation(yaw + 0.03 * std::cos(0.3 * t), 0.02 * std::sin(w * 0.4 * t), 0.0, 0.0);
      break;
    }
    case SimScenario::kStandingStill: {
      // Exactly the same pose at every instant (the images differ only by the sensor noise).
      pose.position_w = Eigen::Vector3d(0.3, -0.2, 1.4);
      pose.rotation_wc = Orientation(0.4, 0.05, 0.0, 0.0);
      break;
    }
    case SimScenario::kLeaveView: {
      // A slow walk along y, facing +x; from 3 s to 5 s the view tilts up to 85 degrees
      // (only sky in the image from about 4 s), stays there until 8 s, and comes back down
      // by 10 s. Tilt profile: half-cosine ramps (peak rate 1.1 rad/s).
      const double up = 85.0 * kPi / 180.0;
      double pitch = 0.0;
      if (t >= 3.0 && t < 5.0) pitch = up * 0.5 * (1.0 - std::cos(kPi * (t - 3.0) / 2.0));
      else if (t >= 5.0 && t < 8.0) pitch = up;
      else if (t >= 8.0 && t < 10.0) pitch = up * 0.5 * (1.0 + std::cos(kPi * (t - 8.0) / 2.0));
      pose.position_w = Eigen::Vector3d(-1.0, -2.0 + 0.25 * t, 1.5);
      pose.rotation_wc = Orientation(0.1 * std::sin(0.4 * t), pitch, 0.0, 0.0);
      break;
    }
    case SimScenario::kSpin180: {
      // Still until 2 s, a 180-degree yaw in 2 s (half-cosine: peak 2.47 rad/s), still
      // until 7 s, the same spin back by 9 s, then still. The camera centre never moves.
      double yaw = 0.0;
      if (t >= 2.0 && t < 4.0) yaw = kPi * 0.5 * (1.0 - std::cos(kPi * (t - 2.0) / 2.0));
      else if (t >= 4.0 && t < 7.0) yaw = kPi;
      else if (t >= 7.0 && t < 9.0) yaw = kPi * 0.5 * (1.0 + std::cos(kPi * (t - 7.0) / 2.0));
      pose.position_w = Eigen::Vector3d(0.0, 0.0, 1.5);
      pose.rotation_wc = Orientation(0.5 + yaw, 0.05, 0.0, 0.0);
      break;
    }
    case SimScenario::kTextureRich: {
      const double x = 1.5 * t;
      pose.position_w = Eigen::Vector3d(x, 0.05 * std::sin(0.5 * t), 1.2 + 0.03 * std::sin(w * 0.3 * t));
      pose.rotation_wc = Orientation(kPi / 2.0 + 0.1 * std::sin(w * 0.1 * t), 0.03 * std::sin(w * 0.25 * t), 0.0, 0.0);
      break;
    }
  }
  return pose;
}

}  // namespace swba::drivers
