#include "estimator/frontend/ransac.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <cmath>

#include "estimator/core/xorshift.hpp"
#include "estimator/geometry/se3.hpp"

namespace swba::frontend {
namespace {

inline bool IsInlier(const StereoPinhole& cam, const Mat3& R, const Vec3& t, const PointPair& p,
                     double threshold_px) noexcept {
  Vec3 uvu;
  if (!cam.Project(R * p.p_prev + t, &uvu).ok()) return false;
  const Vec3 e = (uvu - p.uvu_cur).cwiseAbs();
  return e.maxCoeff() < threshold_px;
}

// Gauss-Newton on the stereo reprojection error of the pairs idx[0..m), from (R, t), at
// most kGaussNewtonIterations: the 3D least-squares fit weighs the depth error of far
// points (which grows with z^2) as much as that of near ones; the pixels do not.
void RefineReprojection(const StereoPinhole& cam, const VectorRef<PointPair>& pairs,
                        const int* idx, int m, Mat3* R, Vec3* t) noexcept {
  SE3 T(SO3::FromMatrix(*R), *t);
  for (int it = 0; it < kGaussNewtonIterations; ++it) {
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    for (int k = 0; k < m; ++k) {
      const PointPair& p = pairs[static_cast<std::size_t>(idx[k])];
      Vec3 uvu;
      Mat36 J;
      if (!cam.ProjectWorld(T, p.p_prev, &uvu, &J).ok()) continue;
      const Vec3 r = uvu - p.uvu_cur;
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    const Vec6 delta = H.ldlt().solve(-g);  // left perturbation [rho; phi]
    if (!delta.allFinite()) return;
    T = SE3::Exp(delta) * T;
    if (delta.squaredNorm() < 1e-16) break;
  }
  *R = T.rotation().Matrix();
  *t = T.translation();
}

}  // namespace

bool FitRigid(const Vec3* src, const Vec3* dst, const int* idx, int n, Mat3* R, Vec3* t) noexcept {
  if (n < 3) return false;
  Vec3 cs = Vec3::Zero(), cd = Vec3::Zero();
  for (int k = 0; k < n; ++k) {
    cs += src[idx[k]];
    cd += dst[idx[k]];
  }
  cs /= n;
  cd /= n;
  Mat3 H = Mat3::Zero();
  for (int k = 0; k < n; ++k) H += (src[idx[k]] - cs) * (dst[idx[k]] - cd).transpose();
  // Fixed-size SVD: no heap.
  const Eigen::JacobiSVD<Mat3> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  // A degenerate (collinear) sample has two vanishing singular values.
  if (!(svd.singularValues()(1) > 1e-9 * (1.0 + svd.singularValues()(0)))) return false;
  Mat3 D = Mat3::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0) D(2, 2) = -1.0;
  *R = svd.matrixV() * D * svd.matrixU().transpose();
  *t = cd - *R * cs;
  return R->allFinite() && t->allFinite();
}

RansacResult RansacRigid(const StereoPinhole& cam, const VectorRef<PointPair>& pairs,
                         const Vec3* dst_points, double threshold_px, std::uint32_t seed,
                         bool* inlier, int iterations) noexcept {
  RansacResult best;
  const int n = static_cast<int>(pairs.size());
  for (int i = 0; i < n; ++i) inlier[i] = false;
  if (n < kRansacMinPoints) return best;
  // The sources as a plain array for FitRigid.
  Vec3 src[kMaxFeatures];
  for (int i = 0; i < n; ++i) src[i] = pairs[static_cast<std::size_t>(i)].p_prev;
  std::uint32_t state = seed == 0 ? 0x9e3779b9u : seed;
  if (iterations > kRansacIterations) iterations = kRansacIterations;
  for (int it = 0; it < iterations; ++it) {
    int s[3];
    s[0] = static_cast<int>(XorShift(&state) % static_cast<std::uint32_t>(n));
    do { s[1] = static_cast<int>(XorShift(&state) % static_cast<std::uint32_t>(n)); } while (s[1] == s[0]);
    do { s[2] = static_cast<int>(XorShift(&state) % static_cast<std::uint32_t>(n)); } while (s[2] == s[0] || s[2] == s[1]);
    Mat3 R;
    Vec3 t;
    ++best.iterations;
    if (!FitRigid(src, dst_points, s, 3, &R, &t)) continue;
    int count = 0;
    for (int i = 0; i < n; ++i) {
      count += IsInlier(cam, R, t, pairs[static_cast<std::size_t>(i)], threshold_px) ? 1 : 0;
    }
    if (count > best.inliers) {
      best.inliers = count;
      best.R = R;
      best.t = t;
    }
  }
  if (best.inliers < 3) return best;
  // Local optimisation (Chum et al., "Locally optimized RANSAC", DAGM 2003, reduced to
  // its core): refine on the inliers by Gauss-Newton on the reprojection error and
  // reclassify, a fixed kRefitRounds times, keeping a refit only when it does not lose
  // inliers. A 3-point fit from noisy stereo depth is rough; the threshold is in pixels.
  int idx[kMaxFeatures];
  for (int round = 0; round < kRefitRounds; ++round) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
      if (IsInlier(cam, best.R, best.t, pairs[static_cast<std::size_t>(i)], threshold_px)) idx[m++] = i;
    }
    Mat3 R = best.R;
    Vec3 t = best.t;
    if (m < 3) break;
    RefineReprojection(cam, pairs, idx, m, &R, &t);
    int count = 0;
    for (int i = 0; i < n; ++i) {
      count += IsInlier(cam, R, t, pairs[static_cast<std::size_t>(i)], threshold_px) ? 1 : 0;
    }
    if (count < best.inliers) break;
    best.R = R;
    best.t = t;
    best.inliers = count;
  }
  for (int i = 0; i < n; ++i) {
    inlier[i] = IsInlier(cam, best.R, best.t, pairs[static_cast<std::size_t>(i)], threshold_px);
  }
  best.ok = true;
  return best;
}

}  // namespace swba::frontend
