// SO3/SE3: exp/log round trips (near 0 and near pi), group axioms, adjoint identities,
// and every Jacobian against central finite differences.
#include <cmath>

#include "estimator/geometry/se3.hpp"
#include "numeric_diff.hpp"
#include "test_support.hpp"

using swba::Hat;
using swba::Mat3;
using swba::Mat6;
using swba::SE3;
using swba::SO3;
using swba::Vec3;
using swba::Vec6;
using swba::test::NumericJacobian;
using swba::test::RelErr;
using swba::test::Uniform;

namespace {
constexpr double kPi = 3.14159265358979323846;

Vec3 RandomAxis() {
  Vec3 v(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
  return v.normalized();
}
// Rotation vectors covering the interesting regimes: tiny, ordinary, close to pi.
Vec3 RandomRotationVector(int regime) {
  const Vec3 a = RandomAxis();
  switch (regime % 4) {
    case 0: return a * Uniform(0.0, 1e-9);
    case 1: return a * Uniform(1e-6, 2e-4);  // around the Taylor switch
    case 2: return a * Uniform(0.01, 3.0);
    default: return a * (kPi - Uniform(1e-9, 1e-3));
  }
}
Vec6 RandomTwist(int regime) {
  Vec6 xi;
  xi.head<3>() = Vec3(Uniform(-5, 5), Uniform(-5, 5), Uniform(-5, 5));
  xi.tail<3>() = RandomRotationVector(regime);
  return xi;
}
double RotationDistance(const SO3& a, const SO3& b) { return (a.Inverse() * b).Log().norm(); }
}  // namespace

TEST_CASE("SO3: Exp(Log(R)) == R and Log(Exp(phi)) == phi in every regime") {
  for (int i = 0; i < 2000; ++i) {
    const Vec3 phi = RandomRotationVector(i);
    const SO3 R = SO3::Exp(phi);
    const Vec3 back = R.Log();
    INFO("i=" << i << " |phi|=" << phi.norm());
    CHECK((back - phi).norm() < 1e-9 * (1.0 + phi.norm()));
    CHECK(RotationDistance(SO3::Exp(back), R) < 1e-12);
    CHECK((R.Matrix() * R.Matrix().transpose() - Mat3::Identity()).norm() < 1e-12);
  }
  // Exactly pi and exactly zero.
  const SO3 half_turn = SO3::Exp(Vec3(0, 0, kPi));
  CHECK(std::fabs(half_turn.Log().norm() - kPi) < 1e-12);
  CHECK(SO3::Exp(Vec3::Zero()).Log().norm() == 0.0);
}

TEST_CASE("SO3: hat/vee, adjoint and FromMatrix projection") {
  const Vec3 a(0.3, -1.2, 2.0), b(-0.7, 0.1, 0.5);
  CHECK((Hat(a) * b - a.cross(b)).norm() < 1e-15);
  CHECK((swba::Vee(Hat(a)) - a).norm() == 0.0);
  for (int i = 0; i < 200; ++i) {
    const SO3 R = SO3::Exp(RandomRotationVector(i));
    const Vec3 d = RandomRotationVector(i + 2) * 0.1;
    // R Exp(d) R^T = Exp(Ad_R d)
    CHECK(RotationDistance(R * SO3::Exp(d) * R.Inverse(), SO3::Exp(R.Adjoint() * d)) < 1e-12);
    // A rotation rounded to 6 digits projects back onto SO(3) near where it was.
    Mat3 m = R.Matrix();
    for (int k = 0; k < 9; ++k) m.data()[k] = std::round(m.data()[k] * 1e6) / 1e6;
    const SO3 P = SO3::FromMatrix(m);
    CHECK((P.Matrix() * P.Matrix().transpose() - Mat3::Identity()).norm() < 1e-12);
    CHECK(RotationDistance(P, R) < 3e-6);
  }
}

TEST_CASE("SO3: left and right Jacobians and their inverses match finite differences") {
  for (int i = 0; i < 1000; ++i) {
    const Vec3 phi = RandomRotationVector(i);
    if (phi.norm() > kPi - 1e-3) continue;  // the FD step must stay inside (0, pi)
    const SO3 R = SO3::Exp(phi);
    // Exp(phi + d) = Exp(J_l d) Exp(phi)  =>  J_l = d/dd Log(Exp(phi + d) Exp(phi)^-1)
    const Mat3 Jl_num = NumericJacobian<3, 3>(
        [&](const Vec3& d) { return (SO3::Exp(phi + d) * R.Inverse()).Log(); });
    const Mat3 Jr_num = NumericJacobian<3, 3>(
        [&](const Vec3& d) { return (R.Inverse() * SO3::Exp(phi + d)).Log(); });
    INFO("i=" << i << " |phi|=" << phi.norm());
    CHECK(RelErr(SO3::LeftJacobian(phi), Jl_num) < 1e-7);
    CHECK(RelErr(SO3::RightJacobian(phi), Jr_num) < 1e-7);
    CHECK((SO3::LeftJacobianInverse(phi) * SO3::LeftJacobian(phi) - Mat3::Identity()).norm() <
          1e-9);
    CHECK((SO3::RightJacobianInverse(phi) * SO3::RightJacobian(phi) - Mat3::Identity()).norm() <
          1e-9);
  }
}

TEST_CASE("SE3: group axioms, inverse, exp/log round trip") {
  for (int i = 0; i < 1000; ++i) {
    const SE3 A = SE3::Exp(RandomTwist(i));
    const SE3 B = SE3::Exp(RandomTwist(i + 1));
    const SE3 C = SE3::Exp(RandomTwist(i + 2));
    const Vec3 p(Uniform(-10, 10), Uniform(-10, 10), Uniform(-10, 10));
    // associativity and action
    CHECK((((A * B) * C) * p - (A * (B * C)) * p).norm() < 1e-9);
    CHECK(((A * B) * p - A * (B * p)).norm() < 1e-9);
    // identity and inverse
    CHECK(((A * A.Inverse()) * p - p).norm() < 1e-9);
    CHECK(((A.Inverse() * A) * p - p).norm() < 1e-9);
    CHECK(((SE3() * A) * p - A * p).norm() < 1e-12);
    // exp(log(T)) == T
    const Vec6 xi = A.Log();
    const SE3 A2 = SE3::Exp(xi);
    CHECK((A2.Matrix() - A.Matrix()).norm() < 1e-9);
    // and log(exp(xi)) == xi when |phi| < pi
    const Vec6 t = RandomTwist(i);
    if (t.tail<3>().norm() < kPi - 1e-6) CHECK(RelErr(SE3::Exp(t).Log(), t) < 1e-8);
  }
}

TEST_CASE("SE3: adjoint identities") {
  for (int i = 0; i < 500; ++i) {
    const SE3 T = SE3::Exp(RandomTwist(i));
    const SE3 U = SE3::Exp(RandomTwist(i + 3));
    Vec6 d = RandomTwist(i + 2) * 0.1;
    // T Exp(d) T^-1 = Exp(Ad_T d)
    const SE3 lhs = T * SE3::Exp(d) * T.Inverse();
    const SE3 rhs = SE3::Exp(T.Adjoint() * d);
    CHECK((lhs.Matrix() - rhs.Matrix()).norm() < 1e-8 * (1.0 + T.translation().norm()));
    // Ad_{TU} = Ad_T Ad_U, Ad_{T^-1} = Ad_T^-1
    CHECK(RelErr((T * U).Adjoint(), T.Adjoint() * U.Adjoint()) < 1e-10);
    CHECK(RelErr(T.Inverse().Adjoint() * T.Adjoint(), Mat6::Identity()) < 1e-10);
  }
}

TEST_CASE("SE3: left/right Jacobians and inverses match finite differences") {
  for (int i = 0; i < 1000; ++i) {
    const Vec6 xi = RandomTwist(i);
    if (xi.tail<3>().norm() > kPi - 1e-3) continue;
    const SE3 T = SE3::Exp(xi);
    const Mat6 Jl_num = NumericJacobian<6, 6>(
        [&](const Vec6& d) { return (SE3::Exp(xi + d) * T.Inverse()).Log(); });
    const Mat6 Jr_num = NumericJacobian<6, 6>(
        [&](const Vec6& d) { return (T.Inverse() * SE3::Exp(xi + d)).Log(); });
    INFO("i=" << i << " |phi|=" << xi.tail<3>().norm());
    CHECK(RelErr(SE3::LeftJacobian(xi), Jl_num) < 1e-6);
    CHECK(RelErr(SE3::RightJacobian(xi), Jr_num) < 1e-6);
    CHECK((SE3::LeftJacobianInverse(xi) * SE3::LeftJacobian(xi) - Mat6::Identity()).norm() < 1e-8);
    CHECK((SE3::RightJacobianInverse(xi) * SE3::RightJacobian(xi) - Mat6::Identity()).norm() <
          1e-8);
  }
}

TEST_CASE("SE3: the left perturbation of a transformed point is [I, -hat(p')]") {
  for (int i = 0; i < 500; ++i) {
    const SE3 T = SE3::Exp(RandomTwist(i));
    const Vec3 p(Uniform(-10, 10), Uniform(-10, 10), Uniform(-10, 10));
    const Vec3 q = T * p;
    Eigen::Matrix<double, 3, 6> J;
    J.block<3, 3>(0, 0) = Mat3::Identity();
    J.block<3, 3>(0, 3) = -Hat(q);
    const auto J_num = NumericJacobian<3, 6>([&](const Vec6& d) { return (SE3::Exp(d) * T) * p; });
    CHECK(RelErr(J, J_num) < 1e-7);
  }
}
