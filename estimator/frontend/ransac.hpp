// Outlier rejection on 3D-3D stereo correspondences: RANSAC over rigid motions fitted to
// three points (Kabsch / Umeyama, "Least-squares estimation of transformation parameters
// between two point patterns", PAMI 1991, without scale), scored by reprojection into the
// current rectified stereo pair, then refitted on all inliers.
//
// Fixed budget: kRansacIterations = 64 samples. With half the points outliers a 3-point
// sample is clean with p = 1/8 and 64 samples all miss with 0.875^64 = 2e-4; the refit on
// the inliers follows (kRefitRounds x kGaussNewtonIterations Gauss-Newton steps on the
// reprojection error, fixed). Deterministic: a xorshift32 generator seeded per call.
#pragma once

#include <cstdint>

#include "common/static_vector.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "estimator/core/capacities.hpp"
#include "estimator/geometry/types.hpp"

namespace swba::frontend {

constexpr int kRansacIterations = 64;
constexpr int kRansacMinPoints = 6;
constexpr int kRefitRounds = 3;            // refinements on the inliers after the sampling
constexpr int kGaussNewtonIterations = 5;  // per refinement

struct PointPair {
  Vec3 p_prev;   // triangulated in the previous rectified left frame [m]
  Vec3 uvu_cur;  // observation (uL, vL, uR) in the current frame [px]
};

struct RansacResult {
  Mat3 R = Mat3::Identity();  // previous -> current rectified left frame
  Vec3 t = Vec3::Zero();      // [m]
  int inliers = 0;
  int iterations = 0;
  bool ok = false;
};

// Least-squares rigid motion dst ~ R src + t over `n` pairs (indices into the arrays).
bool FitRigid(const Vec3* src, const Vec3* dst, const int* idx, int n, Mat3* R, Vec3* t) noexcept;

// Marks inlier[i] for every pair whose reprojection error (max over uL, vL, uR) is below
// threshold_px. `dst_points` (the current triangulation of each pair) feed the fits.
// `iterations` hypotheses are sampled, in [1, kRansacIterations] (the front-end's per-frame
// cap may grant fewer than the default).
RansacResult RansacRigid(const StereoPinhole& cam, const VectorRef<PointPair>& pairs,
                         const Vec3* dst_points, double threshold_px, std::uint32_t seed,
                         bool* inlier, int iterations = kRansacIterations) noexcept;

}  // namespace swba::frontend
