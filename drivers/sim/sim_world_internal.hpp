// What the files of SimWorld share (sim_world.cpp: the scenes, texture and landmarks;
// sim_trajectory.cpp: the scenario poses; sim_hallway.cpp: the hallway figure-eight's
// scene and path; sim_render.cpp: the renderer).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "drivers/sim/sim_types.hpp"

namespace swba::drivers::sim_detail {

constexpr double kPi = 3.14159265358979323846;

// The corridor loop's lap: a rounded rectangle of centreline corners (0,0), (16,0),
// (16,10), (0,10), driven counter-clockwise from (kLoopRadius, 0) heading +x.
constexpr double kLoopLength = 16.0;  // [m]
constexpr double kLoopWidth = 10.0;   // [m]
constexpr double kLoopRadius = 0.8;   // corner radius [m]
constexpr double kLoopSpeed = 1.0;    // [m/s]
// Length of one lap [m]: 2 (16 + 10) - 8 r + 2 pi r = 50.63 m.
double LoopPerimeter() noexcept;
// The centreline point and heading [rad] at arc length s [m] (any s: laps repeat).
void LoopPoint(double s, Eigen::Vector2d* p, double* heading) noexcept;

// Left camera orientation for a heading psi in the world's x-y plane (world z up), with
// pitch, roll and an extra yaw applied in the camera frame [rad].
Eigen::Quaterniond Orientation(double heading, double pitch, double roll, double extra_yaw) noexcept;

// The corridor loop's pose for a centreline point and heading at time t [s]: height
// 1.2 m with a 2 cm bob, small pitch, roll and yaw oscillations (the corridor's own).
RigPose LoopPose(const Eigen::Vector2d& p, double heading, double t) noexcept;

// The hallway figure-eight (sim_hallway.cpp): the tour of three left laps and one right
// lap [m], and the pose at time t [s] (tours repeat).
double HallwayTourLength() noexcept;
RigPose HallwayPoseAt(double t) noexcept;

}  // namespace swba::drivers::sim_detail
