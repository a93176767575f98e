// What the three files of SimWorld share (sim_world.cpp: the scenes, texture and
// landmarks; sim_trajectory.cpp: the scenario poses; sim_render.cpp: the renderer).
#pragma once

namespace swba::drivers::sim_detail {

constexpr double kPi = 3.14159265358979323846;

}  // namespace swba::drivers::sim_detail
