// Reader for stereo BA problems in the GTSAM VO text format (host tools and benchmarks):
//   calibration: fx fy skew u0 v0 baseline
//   poses:       id r00 r01 r02 tx r10 ... 0 0 0 1   (row-major 4x4 camera-to-world)
//   factors:     pose_id landmark_id uL uR v X Y Z   (XYZ in that pose's camera frame)
#pragma once

#include <string>

#include "synthetic_ba.hpp"

namespace swba::synth {

struct GtsamReadReport {
  Status status;              // non-ok: malformed input (line number inside)
  const char* file = "";      // which of the three files the status is about
  std::uint32_t skipped = 0;  // factor lines with non-finite numbers (not used)
  std::uint32_t rotations_projected = 0;  // pose rotations moved onto SO(3)
  double max_rotation_fix = 0.0;          // largest |R_file - R_projected| (Frobenius)
  std::vector<long> pose_ids;             // file id of each pose, in file order
};

// Fills `out` (first pose in the file fixed; landmarks initialised from their first
// finite factor line). Observations are grouped by landmark and sorted by pose.
GtsamReadReport ReadGtsam(const std::string& calibration, const std::string& poses,
                          const std::string& factors, Problem* out);

bool WriteGtsamPoses(const Problem& p, const std::vector<long>& ids, const std::string& path);

}  // namespace swba::synth
