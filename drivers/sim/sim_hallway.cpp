// The hallway figure-eight: two rectangular corridor loops that share their middle corridor,
// driven three laps round the left loop, then once round the right one (a sequence for
// loop closure: revisits of every kind, and a new loop after them). The scene
// (SimWorld::AddHallway) and the path (HallwayPoseAt).
//
// Centreline (metres, world z up): the shared corridor runs along x = 0 from y = 0 to
// y = 16; the left loop closes through x = -10, the right one through x = +10, both through
// the cross corridors y = 0 and y = 16. Each loop is the corridor loop's lap (16 m x 10 m,
// 0.8 m corner radius, 50.63 m) turned by 90 degrees; the right loop is the left one
// mirrored in x = 0. Both enter the shared corridor at (0, 0.8) heading +y, so every lap
// starts and ends there: the left loop turns left at (0, 16), the right loop turns right.
// Corridors are 2 m wide and 2.6 m high, textured as the corridor loop's (walls 100
// texels/m, floor and ceiling 60), with 0.45 m boxes against the walls.
#include <cmath>

#include "drivers/sim/sim_world.hpp"
#include "drivers/sim/sim_world_internal.hpp"

namespace swba::drivers {
namespace sim_detail {
namespace {

constexpr int kHallwayLeftLaps = 3;  // then one lap of the right loop

}  // namespace

double HallwayTourLength() noexcept { return (kHallwayLeftLaps + 1) * LoopPerimeter(); }

RigPose HallwayPoseAt(double t) noexcept {
  const double lap_length = LoopPerimeter();
  const double tour = HallwayTourLength();
  double s = std::fmod(kLoopSpeed * t, tour);
  if (s < 0.0) s += tour;
  int lap = static_cast<int>(s / lap_length);
  if (lap > kHallwayLeftLaps) lap = kHallwayLeftLaps;  // rounding at the end of the tour
  Eigen::Vector2d c;
  double heading = 0.0;
  LoopPoint(s - lap * lap_length, &c, &heading);
  // The corridor lap turned by +90 degrees: (x, y) -> (-y, x), heading + pi/2.
  Eigen::Vector2d p(-c.y(), c.x());
  heading += kPi / 2.0;
  if (lap == kHallwayLeftLaps) {  // the right loop: mirrored in x = 0
    p.x() = -p.x();
    heading = kPi - heading;
  }
  return LoopPose(p, heading, t);
}

}  // namespace sim_detail

// The outer walls (each cross corridor's in two halves, one per loop), the walls of the two
// blocks the loops run round, floor and ceiling per loop, and eleven boxes: five in each
// loop, one in the shared corridor.
void SimWorld::AddHallway() noexcept {
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX(), ey = Eigen::Vector3d::UnitY(),
                        ez = Eigen::Vector3d::UnitZ();
  const double h = 2.6;
  // Outer walls: y = -1 and y = 17 from x = -11 to 11, x = -11 and x = 11 from y = -1 to 17.
  AddWall({-11, -1, 0}, ex, 11, ez, h, 1.0f, true, 100);
  AddWall({0, -1, 0}, ex, 11, ez, h, 0.95f, true, 100);
  AddWall({-11, 17, 0}, ex, 11, ez, h, 0.9f, true, 100);
  AddWall({0, 17, 0}, ex, 11, ez, h, 1.0f, true, 100);
  AddWall({-11, -1, 0}, ey, 18, ez, h, 0.9f, true, 100);
  AddWall({11, -1, 0}, ey, 18, ez, h, 0.85f, true, 100);
  // The blocks: x = -9..-1 and x = 1..9, y = 1..15.
  for (int side = -1; side <= 1; side += 2) {
    const double x0 = side < 0 ? -9.0 : 1.0;
    const float albedo = side < 0 ? 0.85f : 0.95f;
    AddWall({x0, 1, 0}, ex, 8, ez, h, albedo, true, 100);
    AddWall({x0, 15, 0}, ex, 8, ez, h, albedo, true, 100);
    AddWall({x0, 1, 0}, ey, 14, ez, h, 0.95f, true, 100);
    AddWall({x0 + 8, 1, 0}, ey, 14, ez, h, 0.9f, true, 100);
  }
  AddWall({-11, -1, 0}, ex, 11, ey, 18, 0.7f, true, 60);
  AddWall({0, -1, 0}, ex, 11, ey, 18, 0.7f, true, 60);
  AddWall({-11, -1, h}, ex, 11, ey, 18, 0.6f, true, 60);
  AddWall({0, -1, h}, ex, 11, ey, 18, 0.6f, true, 60);
  // Box corners against the walls, 0.5 m clear of the centreline; none in the turns.
  const double boxes[11][2] = {{-6, -0.95},  {-10.95, 4}, {-10.95, 11}, {-7, 16.5}, {-3, 16.5},
                               {3, -0.95},   {8, -0.95},  {10.5, 6},    {10.5, 13}, {5, 16.5},
                               {0.5, 7}};
  for (const auto& b : boxes) AddBox({b[0], b[1], 0}, {0.45, 0.45, 1.1}, 0.8f, true, 100.0f);
}

}  // namespace swba::drivers
