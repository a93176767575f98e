// Camera models: projections, analytic Jacobians against finite differences (including
// points at the image edge and far away), and the failure cases.
#include <limits>
#include <cmath>

#include "estimator/camera/pinhole_camera.hpp"
#include "estimator/camera/stereo_pinhole.hpp"
#include "numeric_diff.hpp"
#include "test_support.hpp"

using swba::Mat3;
using swba::Mat36;
using swba::PinholeCamera;
using swba::SE3;
using swba::StatusCode;
using swba::StereoPinhole;
using swba::Vec2;
using swba::Vec3;
using swba::Vec6;
using swba::test::NumericJacobian;
using swba::test::RelErr;
using swba::test::Uniform;

namespace {
StereoPinhole EurocLike() {
  StereoPinhole c;
  c.fx = 458.0;
  c.fy = 457.0;
  c.cx = 367.0;
  c.cy = 248.0;
  c.baseline = 0.11;
  c.width = 752;
  c.height = 480;
  return c;
}
PinholeCamera EurocCam0() {
  PinholeCamera c;
  c.fx = 458.654;
  c.fy = 457.296;
  c.cx = 367.215;
  c.cy = 248.375;
  c.k1 = -0.28340811;
  c.k2 = 0.07395907;
  c.p1 = 0.00019359;
  c.p2 = 1.76187114e-05;
  c.width = 752;
  c.height = 480;
  return c;
}
// A point that lands at pixel (u, v) at depth z.
Vec3 PointAt(const StereoPinhole& c, double u, double v, double z) {
  return Vec3((u - c.cx) / c.fx * z, (v - c.cy) / c.fy * z, z);
}
}  // namespace

TEST_CASE("StereoPinhole: projection and triangulation are inverse") {
  const StereoPinhole cam = EurocLike();
  REQUIRE_OK(cam.Validate());
  for (int i = 0; i < 1000; ++i) {
    const Vec3 p = PointAt(cam, Uniform(0, 751), Uniform(0, 479), Uniform(0.2, 80.0));
    Vec3 uvu = Vec3::Zero(), back = Vec3::Zero();
    REQUIRE_OK(cam.Project(p, &uvu));
    CHECK(uvu.x() - uvu.z() == Approx(cam.fx * cam.baseline / p.z()));
    REQUIRE_OK(cam.Triangulate(uvu, &back));
    CHECK((back - p).norm() < 1e-9 * p.z());
  }
}

TEST_CASE("StereoPinhole: Jacobians w.r.t. point, pose and world point match finite differences") {
  const StereoPinhole cam = EurocLike();
  // Points at the image corners and edges, near and far (KITTI-like 50-1000 m), and
  // poses with tiny and large rotations.
  const double depths[] = {0.3, 2.0, 15.0, 60.0, 1000.0};
  const double us[] = {0.0, 1.0, 367.0, 750.0, 751.0};
  const double vs[] = {0.0, 240.0, 479.0};
  int n = 0;
  for (double z : depths) {
    for (double u : us) {
      for (double v : vs) {
        const Vec3 p_c = PointAt(cam, u, v, z);
        Vec3 uvu;
        Mat3 J;
        REQUIRE_OK(cam.Project(p_c, &uvu, &J));
        const double h = 1e-6 * z;
        const Mat3 J_num = NumericJacobian<3, 3>(
            [&](const Vec3& d) {
              Vec3 out;
              (void)cam.Project(p_c + d, &out);
              return out;
            },
            h);
        CHECK(RelErr(J, J_num) < 1e-6);

        const Vec6 xi = (Vec6() << Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1),
                         (n % 2 ? 1e-9 : 0.8) * Vec3(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1)))
                            .finished();
        const SE3 T_cw = SE3::Exp(xi);
        const Vec3 p_w = T_cw.Inverse() * p_c;
        Mat36 Jp;
        Mat3 Jx;
        REQUIRE_OK(cam.ProjectWorld(T_cw, p_w, &uvu, &Jp, &Jx));
        const auto Jp_num = NumericJacobian<3, 6>([&](const Vec6& d) {
          Vec3 out;
          (void)cam.ProjectWorld(SE3::Exp(d) * T_cw, p_w, &out);
          return out;
        });
        const auto Jx_num = NumericJacobian<3, 3>(
            [&](const Vec3& d) {
              Vec3 out;
              (void)cam.ProjectWorld(T_cw, p_w + d, &out);
              return out;
            },
            h);
        INFO("u=" << u << " v=" << v << " z=" << z);
        CHECK(RelErr(Jp, Jp_num) < 1e-5);
        CHECK(RelErr(Jx, Jx_num) < 1e-6);
        ++n;
      }
    }
  }
  CHECK(n == 75);
}

TEST_CASE("StereoPinhole: behind the camera, at infinity and NaN give a clear Status") {
  const StereoPinhole cam = EurocLike();
  Vec3 uvu(1, 2, 3);
  const Vec3 keep = uvu;
  auto st = cam.Project(Vec3(0.1, 0.1, -2.0), &uvu);
  CHECK(st.code() == StatusCode::kOutOfRange);
  CHECK(std::string(st.message()).find("behind") != std::string::npos);
  CHECK(cam.Project(Vec3(0.0, 0.0, 0.0), &uvu).code() == StatusCode::kOutOfRange);
  CHECK(cam.Project(Vec3(0.0, 0.0, std::numeric_limits<double>::infinity()), &uvu).code() == StatusCode::kInvalidArgument);
  CHECK(cam.Project(Vec3(std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0), &uvu).code() == StatusCode::kInvalidArgument);
  CHECK(uvu == keep);  // outputs untouched on failure
  Vec3 p;
  CHECK(cam.Triangulate(Vec3(100, 100, 100), &p).code() == StatusCode::kOutOfRange);  // zero disparity
  CHECK(cam.Triangulate(Vec3(100, 100, 101), &p).code() == StatusCode::kOutOfRange);  // negative
  CHECK(cam.Triangulate(Vec3(std::numeric_limits<double>::quiet_NaN(), 100, 90), &p).code() == StatusCode::kInvalidArgument);
  StereoPinhole bad = cam;
  bad.fx = -1.0;
  CHECK(bad.Validate().code() == StatusCode::kOutOfRange);
  bad = cam;
  bad.cy = std::numeric_limits<double>::quiet_NaN();
  CHECK(bad.Validate().code() == StatusCode::kInvalidArgument);
  bad = cam;
  bad.baseline = 0.0;
  CHECK(bad.Validate().code() == StatusCode::kOutOfRange);
}

TEST_CASE("PinholeCamera: distortion Jacobian and projection Jacobian match finite differences") {
  const PinholeCamera cam = EurocCam0();
  REQUIRE_OK(cam.Validate());
  for (int i = 0; i < 1000; ++i) {
    const Vec2 m(Uniform(-0.8, 0.8), Uniform(-0.55, 0.55));
    swba::Mat2 J;
    (void)cam.Distort(m, &J);
    const auto J_num = NumericJacobian<2, 2>([&](const Vec2& d) { return cam.Distort(m + d); });
    CHECK(RelErr(J, J_num) < 1e-7);
    const Vec3 p(m.x() * 3.0, m.y() * 3.0, 3.0);
    Vec2 uv;
    Eigen::Matrix<double, 2, 3> Jp;
    REQUIRE_OK(cam.Project(p, &uv, &Jp));
    const auto Jp_num = NumericJacobian<2, 3>([&](const Vec3& d) {
      Vec2 out;
      (void)cam.Project(p + d, &out);
      return out;
    });
    CHECK(RelErr(Jp, Jp_num) < 1e-6);
  }
}

TEST_CASE("PinholeCamera: undistortion inverts distortion over the whole EuRoC image") {
  const PinholeCamera cam = EurocCam0();
  double worst = 0.0;
  for (int v = 0; v < cam.height; v += 16) {
    for (int u = 0; u < cam.width; u += 16) {
      Vec2 m;
      REQUIRE_OK(cam.Unproject(Vec2(u, v), &m));
      Vec2 uv;
      REQUIRE_OK(cam.Project(Vec3(m.x(), m.y(), 1.0), &uv));
      worst = std::max(worst, (uv - Vec2(u, v)).norm());
    }
  }
  CHECK(worst < 1e-8);
  Vec2 m;
  CHECK(cam.Unproject(Vec2(std::numeric_limits<double>::quiet_NaN(), 1.0), &m).code() == StatusCode::kInvalidArgument);
  CHECK_FALSE(cam.Project(Vec3(0, 0, -1), &m).ok());
}

namespace {
// A wide fisheye (equidistant, Kannala-Brandt k1..k4) and an OpenCV rational-model camera.
PinholeCamera Fisheye() {
  PinholeCamera c{285.72, 285.93, 421.31, 398.14, -0.0048, 0.0408, 0.0, 0.0, 848, 800};
  c.model = swba::DistortionModel::kEquidistant;
  c.k3 = -0.0385;
  c.k4 = 0.0065;
  return c;
}
PinholeCamera Rational() {
  PinholeCamera c{910.2, 909.8, 641.5, 362.4, -0.29, 0.11, 0.0004, -0.0002, 1280, 720};
  c.k3 = -0.02;
  c.k4 = 0.012;
  c.k5 = 0.003;
  c.k6 = 0.0005;
  return c;
}
}  // namespace

TEST_CASE("PinholeCamera equidistant and rational: Jacobians match finite differences") {
  for (const PinholeCamera& cam : {Fisheye(), Rational()}) {
    REQUIRE_OK(cam.Validate());
    // Equidistant up to 70 degrees off-axis (tan = 2.75), rational over its image.
    const double reach = cam.model == swba::DistortionModel::kEquidistant ? 1.9 : 0.7;
    for (int i = 0; i < 500; ++i) {
      const Vec2 m(Uniform(-reach, reach), Uniform(-reach, reach));
      swba::Mat2 J;
      (void)cam.Distort(m, &J);
      const auto J_num = NumericJacobian<2, 2>([&](const Vec2& d) { return cam.Distort(m + d); });
      CHECK(RelErr(J, J_num) < 1e-7);
    }
    // At the optical axis the equidistant Jacobian is the identity, not 0/0.
    swba::Mat2 J0;
    const Vec2 d0 = cam.Distort(Vec2::Zero(), &J0);
    CHECK(d0.norm() == 0.0);
    CHECK(J0.allFinite());
  }
}

TEST_CASE("PinholeCamera equidistant and rational: undistortion inverts distortion over the image") {
  for (const PinholeCamera& cam : {Fisheye(), Rational()}) {
    double worst = 0.0;
    int failed = 0;
    for (int v = 0; v < cam.height; v += 16) {
      for (int u = 0; u < cam.width; u += 16) {
        Vec2 m;
        if (!cam.Unproject(Vec2(u, v), &m).ok()) {
          ++failed;
          continue;
        }
        Vec2 uv;
        REQUIRE_OK(cam.Project(Vec3(m.x(), m.y(), 1.0), &uv));
        worst = std::max(worst, (uv - Vec2(u, v)).norm());
      }
    }
    CHECK(worst < 1e-8);
    // The fisheye's corners are past 90 degrees: no pinhole ray, refused rather than folded.
    if (cam.model == swba::DistortionModel::kEquidistant) {
      CHECK(failed > 0);
      Vec2 m;
      CHECK(cam.Unproject(Vec2(0.0, 0.0), &m).code() == StatusCode::kNumericalFailure);
    } else {
      CHECK(failed == 0);
    }
  }
  PinholeCamera bad = Fisheye();
  bad.p1 = 0.01;
  CHECK(bad.Validate().code() == StatusCode::kInvalidArgument);
  bad = Fisheye();
  bad.k4 = std::numeric_limits<double>::infinity();
  CHECK(bad.Validate().index() == 3);
}
