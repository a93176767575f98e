// SimWorld: textured rectangles (planes and boxes), scenario trajectories, and a renderer.
//
// Rendering is ray casting with the per-row data precomputed: for a pixel (u, v) the ray is
//   d_w = R (x_u, y_v, 1),  x_u = (u - cx)/fx, y_v = (v - cy)/fy,
// so for a plane with normal n through o, the depth t = n.(o - c) / n.d_w and the texture
// coordinates (o - c + t d_w).e are ratios of functions linear in x_u along a row. Each
// rectangle is clipped to z > near, projected, and only its bounding box is visited.
// The texture is a seeded multi-scale pattern of rectangles (corners from 3 cm to 2.5 m),
// sampled bilinearly from a mip pyramid chosen by the pixel footprint, so edges are
// anti-aliased and far surfaces do not shimmer (Lucas-Kanade needs both).
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/image_view.hpp"
#include "common/static_vector.hpp"
#include "common/status.hpp"
#include "drivers/sim/sim_types.hpp"
#include "drivers/support/init_buffer.hpp"

namespace swba::drivers {

enum class SimScenario : std::uint8_t {
  kCorridorLoop,        // a rectangular corridor loop driven round and round (1 m/s)
  kOutdoorDrive,        // forward drive on a road between buildings, far backdrop (6 m/s)
  kAggressiveRotation,  // in a room, fast rotation (peaks ~3 rad/s) on a slow path
  kPureRotation,        // in a room, rotation about a fixed camera centre
  kTextureless,         // a straight corridor whose middle 20 m have no texture; there the
                        // view turns to the blank side wall (x = 24..36 m: nothing to see)
  kStandingStill,       // in the room, the rig does not move at all (90 s)
  kLeaveView,           // an open courtyard: the rig tilts up to the empty sky and back
  kSpin180,             // in the room, two fast 180-degree spins in place (yaw, ~2.5 rad/s)
  kTextureRich,         // sideways past a row of slats in front of a dense far wall: the
                        // slats hide and reveal corners, more than the landmark pool holds
  kHallway,             // a figure-eight of two corridor loops sharing their middle corridor:
                        // three laps of the left loop, then one of the right (1 m/s)
};
const char* SimScenarioName(SimScenario scenario) noexcept;

struct SimPlane {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // one corner [m]
  Eigen::Vector3d axis_s = Eigen::Vector3d::UnitX();  // unit edge direction
  Eigen::Vector3d axis_t = Eigen::Vector3d::UnitY();  // unit edge direction, orthogonal to s
  double extent_s = 1.0;  // [m]
  double extent_t = 1.0;  // [m]
  float albedo = 1.0f;    // shade multiplier
  bool textured = true;
  float texels_per_m = 100.0f;  // texture density [1/m]
  float offset_s = 0.0f;        // texture offset [texel]
  float offset_t = 0.0f;
};

class SimWorld {
 public:
  static constexpr std::size_t kMaxPlanes = 320;
  static constexpr std::size_t kMaxLandmarks = 4096;
  static constexpr int kTextureLog2 = 10;  // 1024 x 1024 base level
  static constexpr int kTextureSize = 1 << kTextureLog2;
  static constexpr int kMipLevels = 8;     // 1024 .. 8

  // Builds the scenario's world, its texture and landmarks (all allocation happens here).
  Status Build(SimScenario scenario, std::uint64_t seed, const StereoRigCalibration& calibration) noexcept;

  // True left-camera pose at time t_s [s] since the start of the trajectory.
  RigPose PoseAt(double t_s) const noexcept;
  // Nominal length of the scenario [s] (the corridor: three laps; the hallway: three left
  // laps and one right lap); poses continue past it.
  double DurationS() const noexcept;

  // Renders the view from camera-to-world pose `pose` into `out` (calibration size).
  // noise_amplitude: uniform pixel noise +-[grey levels], 0 = none.
  void Render(const RigPose& pose, int noise_amplitude, std::uint64_t noise_seed,
              MutableImageView out) noexcept;
  // Pose of the right camera for the left pose (rectified rig: +b along left x).
  RigPose RightPose(const RigPose& left) const noexcept;

  // Landmarks visible (unoccluded, inside both images) from the left pose.
  // Returns how many did not fit into `out`.
  std::size_t Observe(const RigPose& left, VectorRef<GtObservation>& out) const noexcept;

  const StereoRigCalibration& calibration() const noexcept { return calibration_; }
  std::size_t plane_count() const noexcept { return planes_.size(); }
  std::size_t landmark_count() const noexcept { return landmark_count_; }
  SimScenario scenario() const noexcept { return scenario_; }

 private:
  struct RowSpan {
    std::int16_t v_min, v_max, u_min, u_max;
  };
  struct PlaneFrame;  // a plane in the camera frame of one Render (sim_render.cpp)

  // The scenes (sim_world.cpp).
  void AddPlane(const SimPlane& plane) noexcept;
  void AddBox(const Eigen::Vector3d& min_corner, const Eigen::Vector3d& size, float albedo,
              bool top, float texels_per_m) noexcept;
  // A rectangle from `origin` along s (length ls [m]) and t (length lt [m]).
  void AddWall(const Eigen::Vector3d& origin, const Eigen::Vector3d& s, double ls, const Eigen::Vector3d& t,
               double lt, float albedo, bool textured, float texels_per_m) noexcept;
  void AddScenePlanes(SimScenario scenario, std::uint64_t seed) noexcept;
  void AddCorridorLoop() noexcept;
  void AddOutdoorDrive(std::uint64_t seed) noexcept;
  void AddRoom(std::uint64_t seed) noexcept;
  void AddTexturelessCorridor() noexcept;
  void AddCourtyard() noexcept;
  void AddSlats(std::uint64_t seed) noexcept;
  void AddHallway() noexcept;  // sim_hallway.cpp
  Status AllocateRenderScratch() noexcept;
  void BuildTexture(std::uint64_t seed) noexcept;
  void BuildLandmarks(std::uint64_t seed) noexcept;
  // Nearest hit depth along the left-camera ray through a world point, over every plane.
  bool Occluded(const Eigen::Vector3d& camera_w, const Eigen::Vector3d& point_w) const noexcept;

  // The renderer (sim_render.cpp).
  float Sample(int level, float s, float t) const noexcept;
  // Fills spans_ and, for every plane in view, its PlaneFrame.
  void ProjectPlanes(const RigPose& pose, int width, int height, PlaneFrame* frames) noexcept;
  // The nearest plane hit of every pixel of row v (y = (v - cy) / fy) into the row scratch.
  void CastRow(int v, float y, const PlaneFrame* frames) noexcept;
  // Row v of `out` from the row scratch; advances the noise generator's state.
  void ShadeRow(int v, float y, int width, float inv_fx2, int noise_amplitude, std::uint64_t* noise_state,
                MutableImageView out) const noexcept;

  SimScenario scenario_ = SimScenario::kCorridorLoop;
  StereoRigCalibration calibration_;
  StaticVector<SimPlane, kMaxPlanes> planes_;
  InitBuffer<std::uint8_t> texture_;  // all mip levels, level 0 first
  std::size_t level_offset_[kMipLevels] = {};
  InitBuffer<Eigen::Vector3d> landmarks_;
  std::size_t landmark_count_ = 0;
  // Per-row scratch of the renderer, sized to the image width at Build.
  InitBuffer<float> depth_;
  InitBuffer<float> tex_s_;
  InitBuffer<float> tex_t_;
  InitBuffer<float> denom_;
  InitBuffer<std::int16_t> plane_id_;
  InitBuffer<float> x_of_u_;
  RowSpan spans_[kMaxPlanes] = {};
};

}  // namespace swba::drivers
