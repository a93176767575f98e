// The loop detector's plain types: a keyframe as the database stores it, the detector's
// configuration, a verified loop and the health counters (docs/loop_closure.md).
#pragma once

#include <cstdint>

#include "estimator/frontend/brief.hpp"
#include "estimator/geometry/se3.hpp"
#include "estimator/loop/loop_capacities.hpp"

namespace swba::loop {

struct Point3f {  // a landmark in its keyframe's rectified left camera frame [m]
  float x = 0.0f, y = 0.0f, z = 0.0f;
};

// One keyframe: its stereo landmarks' BRIEF descriptors and 3D points (the left rectified
// camera frame of the keyframe, z forward), and the pose the estimator gave it.
struct LoopKeyframe {
  std::uint64_t id = 0;           // the caller's keyframe id (unique, increasing)
  std::int64_t timestamp_ns = 0;  // exposure time [ns]
  SE3 T_wc;                       // world_from_camera (left), as the sliding window holds it
  int num_points = 0;             // in [0, kMaxLoopPoints]
  frontend::Descriptor descriptors[kMaxLoopPoints];
  Point3f points[kMaxLoopPoints];
};

// Eviction and retrieval bounds, then the acceptance thresholds of a loop. Defaults are for
// precision: a false loop corrupts a pose graph, a missed one only delays the correction.
struct LoopConfig {
  int capacity = static_cast<int>(kMaxLoopKeyframes);  // keyframes held, 16..kMaxLoopKeyframes
  int protect_recent = 64;        // newest keyframes never evicted, 0..capacity/2
  int exclude_recent = 10;        // newest keyframes never candidates (the window's), 0..capacity
  double min_separation_s = 10.0;  // candidates at least this far back in time [s], 0..1e6
  int max_candidates = 3;         // verified per query, 1..kMaxLoopCandidates
  double min_score = 0.05;        // word-set similarity of a candidate, 0..1 (cosine of the sets)
  int max_hamming = 64;           // BRIEF match distance, of 256 bits, 1..256
  double match_ratio = 0.8;       // best < ratio x second best (Lowe), 0.1..1
  double ransac_threshold_px = 2.0;  // reprojection error of an inlier (max of uL, vL, uR) [px], 0.1..20
  int min_inliers = 20;           // inliers of the rigid fit, 6..kMaxLoopPoints
  double min_inlier_ratio = 0.5;  // inliers / descriptor matches, 0..1
  int min_cells = 5;              // occupied cells of a 4x4 image grid by the inliers, 1..16
  double max_rms_px = 1.0;        // RMS reprojection error of the inliers after the refit [px], 0.05..20
  double min_reverse_fraction = 0.9;  // inliers also within threshold mapped back into the match, 0..1
  // Odometry gate: the loop's position of the query (match pose x T_match_query) within
  // drift_floor_m + max_drift_fraction x the path travelled since the match of the
  // query's own pose. Catches a repeated place (the same texture 10 m further on).
  double max_drift_fraction = 0.05;  // drift allowed per metre of path [m/m], 0..10; 0: no gate
  double drift_floor_m = 0.5;       // drift allowed at any path length [m], 0..1e3
  // A loop's information (LoopConstraint::information) takes the pixel noise as the larger
  // of this and the fit's RMS: a floor for fits that happen to be near-perfect.
  double information_sigma_px = 0.3;  // pixel noise floor of the loop's information [px], 0.01..20
};

// A verified loop: the query keyframe seen from the matched one.
struct LoopConstraint {
  std::uint64_t query_id = 0;
  std::uint64_t match_id = 0;
  std::int64_t query_timestamp_ns = 0;
  std::int64_t match_timestamp_ns = 0;
  SE3 T_match_query;       // p_match = T_match_query p_query (left rectified camera frames)
  int matches = 0;         // descriptor matches
  int inliers = 0;         // rigid-fit inliers (both directions)
  double inlier_ratio = 0.0;  // inliers / matches
  double rms_px = 0.0;     // RMS reprojection error of the inliers [px]
  int cells = 0;           // occupied cells of the 4x4 grid
  double score = 0.0;      // retrieval similarity
  double drift_m = 0.0;    // the loop's query position against the odometry's [m]
  double path_m = 0.0;     // path travelled from the match to the query (odometry) [m]
  // Information of T_match_query over its right perturbation T_match_query Exp(d),
  // d = [rho (m); phi (rad)]: the Gauss-Newton Hessian of the inliers' stereo reprojection
  // residuals at the refit, sum J^T J / (2 sigma^2), sigma = max(rms_px,
  // information_sigma_px); the 2 counts the match's triangulated point as noisy as the
  // query's observation (docs/global_correction.md, "Loop edges from the detector").
  Mat6 information = Mat6::Zero();
};

// Running totals since Init (PX4 style: monotonic, read any time).
struct LoopCounters {
  std::uint64_t inserted = 0;
  std::uint64_t evicted = 0;            // by the eviction policy (database full)
  std::uint64_t rejected_input = 0;     // Insert/Detect calls refused (bad keyframe, not initialised)
  std::uint64_t queries = 0;
  std::uint64_t candidates = 0;         // retrieved and verified
  std::uint64_t few_matches = 0;        // ... fewer descriptor matches than min_inliers
  std::uint64_t few_inliers = 0;        // ... RANSAC failed or fewer inliers than min_inliers
  std::uint64_t low_ratio = 0;          // ... inlier ratio below min_inlier_ratio
  std::uint64_t clustered = 0;          // ... inliers in fewer than min_cells cells
  std::uint64_t high_rms = 0;           // ... RMS after the refit above max_rms_px
  std::uint64_t reverse_failed = 0;     // ... the reverse check below min_reverse_fraction
  std::uint64_t drift_rejected = 0;     // ... the odometry gate
  std::uint64_t accepted = 0;           // loops returned
};

}  // namespace swba::loop
