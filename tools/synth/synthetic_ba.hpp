// Synthetic stereo bundle adjustment problems with ground truth (host side: tests and
// benchmarks). EuRoC-like by default: 752x480, fx = fy = 458, cx = 367, cy = 248,
// baseline 0.11 m, keyframes ~0.2 m apart, landmarks 2-15 m away, tracks of 3-10.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "estimator/ba/problem.hpp"

namespace swba::synth {

struct Config {
  int num_poses = 10;
  int num_landmarks = 400;
  double spacing_m = 0.2;        // distance between consecutive keyframes [m]
  double min_depth_m = 2.0;
  double max_depth_m = 15.0;
  int min_track = 3;
  int max_track = 10;
  double noise_px = 0.5;         // Gaussian pixel noise (sigma) on every coordinate
  double outlier_fraction = 0.05;
  double outlier_min_px = 10.0;
  double outlier_max_px = 40.0;
  double pose_noise_m = 0.03;    // initial pose perturbation (per axis sigma)
  double pose_noise_rad = 0.01;
  std::uint64_t seed = 1;
  StereoPinhole camera = DefaultCamera();

  static StereoPinhole DefaultCamera() {
    StereoPinhole c;
    c.fx = c.fy = 458.0;
    c.cx = 367.0;
    c.cy = 248.0;
    c.baseline = 0.11;
    c.width = 752;
    c.height = 480;
    return c;
  }
};

// A problem that owns its arrays and exposes a BaProblem view of them.
struct Problem {
  StereoPinhole camera;
  std::vector<SE3> poses_gt;       // T_cw
  std::vector<SE3> poses;          // T_cw, current (initial) estimate
  std::vector<std::uint8_t> fixed; // first pose fixed
  std::vector<Vec3> landmarks_gt;
  std::vector<Vec3> landmarks;     // current (initial) estimate
  std::vector<BaObservation> observations;  // grouped by landmark, then pose
  std::vector<std::uint32_t> landmark_begin;
  std::vector<RelativePoseFactor> relative;
  std::uint32_t outliers = 0;

  BaProblem View();
};

// Generates a problem. Landmarks are initialised by triangulating their first stereo
// observation from the (perturbed) initial pose, as a front-end would.
Problem Make(const Config& cfg);

// Writes the problem in the GTSAM VO text format (calibration, poses, factors).
bool WriteGtsam(const Problem& p, const std::string& prefix);

}  // namespace swba::synth
