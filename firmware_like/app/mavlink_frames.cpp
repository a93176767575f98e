#include "firmware_like/app/mavlink_frames.hpp"

#include <cmath>

namespace swba::mavlink {

Vec3 EulerZyx(const Mat3& R) noexcept {
  // R(2,0) = -sin(pitch); clamped so that round-off past +-1 does not give NaN.
  const double s = std::fmax(-1.0, std::fmin(1.0, -R(2, 0)));
  return Vec3(std::atan2(R(2, 1), R(2, 2)), std::asin(s), std::atan2(R(1, 0), R(0, 0)));
}

SE3 BodyInLocal(const SE3& T_local_world, const SE3& T_wc, const SE3& T_body_camera) noexcept {
  return T_local_world * T_wc * T_body_camera.Inverse();
}

SE3 LocalFrameAt(const SE3& T_wc0, const SE3& T_body_camera) noexcept {
  return (T_wc0 * T_body_camera.Inverse()).Inverse();
}

bool PoseCovarianceJacobian(const SE3& T_local_body, const SE3& T_body_camera, Mat6* G) noexcept {
  const Vec3 rpy = EulerZyx(T_local_body.rotation().Matrix());
  const double cr = std::cos(rpy(0)), sr = std::sin(rpy(0));
  const double cp = std::cos(rpy(1)), sp = std::sin(rpy(1));
  if (std::fabs(cp) < 1e-6) return false;
  Mat3 E;
  E << 1.0, sr * sp / cp, cr * sp / cp,  //
      0.0, cr, -sr,                      //
      0.0, sr / cp, cr / cp;
  Mat6 B = Mat6::Zero();
  B.topLeftCorner<3, 3>() = T_local_body.rotation().Matrix();
  B.bottomRightCorner<3, 3>() = E;
  *G = -B * T_body_camera.Adjoint();
  return true;
}

bool ToMavlinkPoseCovariance(const Mat6& cov_camera, const SE3& T_local_body, const SE3& T_body_camera,
                             Mat6* out) noexcept {
  if (!cov_camera.allFinite()) return false;
  Mat6 G;
  if (!PoseCovarianceJacobian(T_local_body, T_body_camera, &G)) return false;
  const Mat6 c = G * cov_camera * G.transpose();
  *out = 0.5 * (c + c.transpose());  // exactly symmetric
  return out->allFinite();
}

void PackUpperTriangle(const Mat6& m, float out[21]) noexcept {
  int k = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = i; j < 6; ++j) out[k++] = static_cast<float>(m(i, j));
  }
}

}  // namespace swba::mavlink
