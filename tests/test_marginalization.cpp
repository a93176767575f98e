// Marginalization is exact in the linear-Gaussian case: marginalize-then-solve equals
// solve-then-discard, also when new factors arrive after the marginalization.
#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "estimator/ba/marginalization.hpp"
#include "test_support.hpp"

namespace {
struct Linear {
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
};
// Random linear least squares 0.5 |J x + r|^2 with full column rank.
Linear RandomLinear(int rows, int cols, unsigned seed) {
  std::srand(seed);
  Linear l;
  l.J = Eigen::MatrixXd::Random(rows, cols);
  l.r = Eigen::VectorXd::Random(rows);
  return l;
}
}  // namespace

TEST_CASE("Linear-Gaussian: marginalize-then-solve equals solve-then-discard") {
  for (int m : {0, 3, 6}) {
    const int n = 30;
    const Linear a = RandomLinear(80, n, 17u + static_cast<unsigned>(m));
    const Eigen::MatrixXd H = a.J.transpose() * a.J;
    const Eigen::VectorXd b = a.J.transpose() * a.r;
    const Eigen::VectorXd x_full = H.ldlt().solve(-b);
    std::vector<double> Hp(static_cast<std::size_t>((n - m) * (n - m))), bp(static_cast<std::size_t>(n - m));
    const swba::MarginalizeResult res = swba::MarginalizeLeading(H.data(), b.data(), n, m, Hp.data(), bp.data());
    CHECK_FALSE(res.psd_repaired);
    Eigen::Map<Eigen::MatrixXd> Hm(Hp.data(), n - m, n - m);
    Eigen::Map<Eigen::VectorXd> bm(bp.data(), n - m);
    const Eigen::VectorXd x_marg = Hm.ldlt().solve(-bm);
    INFO("m = " << m);
    CHECK((x_marg - x_full.tail(n - m)).norm() < 1e-10 * x_full.norm());

    // New factors on the remaining variables after the marginalization.
    const Linear c = RandomLinear(20, n - m, 99u);
    Eigen::MatrixXd H2 = H;
    Eigen::VectorXd b2 = b;
    H2.bottomRightCorner(n - m, n - m) += c.J.transpose() * c.J;
    b2.tail(n - m) += c.J.transpose() * c.r;
    const Eigen::VectorXd x_full2 = H2.ldlt().solve(-b2);
    const Eigen::MatrixXd Hm2 = Hm + c.J.transpose() * c.J;
    const Eigen::VectorXd bm2 = bm + c.J.transpose() * c.r;
    const Eigen::VectorXd x_marg2 = Hm2.ldlt().solve(-bm2);
    CHECK((x_marg2 - x_full2.tail(n - m)).norm() < 1e-10 * x_full2.norm());
  }
}

TEST_CASE("A singular marginalized block is pseudo-inverted and the prior stays PSD") {
  const int n = 18;
  Linear a = RandomLinear(40, n, 5u);
  a.J.col(0).setZero();  // the leaving block has a direction with no information at all
  const Eigen::MatrixXd H = a.J.transpose() * a.J;
  const Eigen::VectorXd b = a.J.transpose() * a.r;
  std::vector<double> Hp(12 * 12), bp(12);
  (void)swba::MarginalizeLeading(H.data(), b.data(), n, 6, Hp.data(), bp.data());
  Eigen::Map<Eigen::MatrixXd> Hm(Hp.data(), 12, 12);
  CHECK(Hm.allFinite());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hm);
  CHECK(es.eigenvalues().minCoeff() >= -1e-9 * es.eigenvalues().maxCoeff());
}

namespace {
// The prior's cost along a unit direction u: 0.5 t^2 u'Hu + t b'u. Bounded below only when
// b'u = 0 wherever u'Hu = 0.
struct PriorAlong {
  double curvature, slope;
};
PriorAlong Along(const Eigen::MatrixXd& H, const Eigen::VectorXd& b, const Eigen::VectorXd& u) {
  return {u.dot(H * u), b.dot(u)};
}
}  // namespace

TEST_CASE("GIVEN a prior whose b lies partly in its null space THEN b loses that part and the prior stays bounded") {
  const int n = 6;
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Random(n, n).householderQr().householderQ();
  // Eigenvalues: four well observed, one exactly unobserved, one slightly negative (the
  // rounding a Schur complement leaves on a direction it does not observe).
  Eigen::VectorXd ev(n);
  ev << 4.0, 3.0, 2.0, 1.0, 0.0, -1e-7;
  const Eigen::MatrixXd H = Q * ev.asDiagonal() * Q.transpose();
  Eigen::VectorXd c(n);
  c << 1.0, -2.0, 0.5, 3.0, 5.0, -7.0;  // b's components along each eigenvector
  const Eigen::VectorXd b = Q * c;
  std::vector<double> Hp(n * n), bp(n);
  const swba::MarginalizeResult res = swba::MarginalizeLeading(H.data(), b.data(), n, 0, Hp.data(), bp.data());
  CHECK(res.psd_repaired);
  const Eigen::Map<Eigen::MatrixXd> Hm(Hp.data(), n, n);
  const Eigen::Map<Eigen::VectorXd> bm(bp.data(), n);
  for (int d = 0; d < n; ++d) {
    const PriorAlong p = Along(Hm, bm, Q.col(d));
    INFO("eigen direction " << d << ": curvature " << p.curvature << ", slope " << p.slope);
    if (d < 4) {
      CHECK(std::fabs(p.curvature - ev(d)) < 1e-12);
      CHECK(std::fabs(p.slope - c(d)) < 1e-12);  // the observed part of b is kept
    } else {
      CHECK(std::fabs(p.curvature) < 1e-12);
      CHECK(std::fabs(p.slope) < 1e-12);  // no information, no gradient: the cost is flat there
    }
  }
}

TEST_CASE("GIVEN a point seen once by a mono view WHEN it is eliminated THEN its pose gains no information") {
  // One pose (6), one point (3), one observation without the stereo row: J = [Jp Jx] is 2 x 9.
  // The point's unknown depth and direction absorb any pose change along the ray, so the
  // marginal information on the pose is exactly zero (the dense Schur complement with a
  // pseudo-inverse, and the limit of any vanishing prior on the point, both give 0).
  Eigen::Matrix<double, 3, 6> Jp = Eigen::Matrix<double, 3, 6>::Random();
  Eigen::Matrix3d Jx = Eigen::Matrix3d::Random();
  Jp.row(2).setZero();
  Jx.row(2).setZero();
  const Eigen::Vector3d r = Eigen::Vector3d::Random();
  Eigen::Matrix<double, 6, 6> H = Jp.transpose() * Jp;  // the pose block, as the window adds it
  Eigen::Matrix<double, 6, 1> b = Jp.transpose() * r;
  const Eigen::Matrix3d V = Jx.transpose() * Jx;        // rank 2
  const Eigen::Vector3d g = Jx.transpose() * r;
  const Eigen::Matrix<double, 6, 3> W = Jp.transpose() * Jx;
  const double* Ws[1] = {W.data()};
  const int idx[1] = {0};
  const int rank = swba::EliminatePoint(V.data(), g.data(), Ws, idx, 1, 6, H.data(), b.data());
  CHECK(rank == 2);
  INFO("pose information left: " << H.norm() << ", gradient " << b.norm());
  CHECK(H.norm() < 1e-9 * (Jp.transpose() * Jp).norm());
  CHECK(b.norm() < 1e-9 * (Jp.transpose() * r).norm());

  // A stereo observation (full rank V): the usual Schur complement, as the dense formula.
  Eigen::Matrix<double, 3, 6> Jp3 = Eigen::Matrix<double, 3, 6>::Random();
  const Eigen::Matrix3d Jx3 = Eigen::Matrix3d::Random();
  Eigen::Matrix<double, 6, 12> J = Eigen::Matrix<double, 6, 12>::Zero();  // two poses see it
  Eigen::Matrix<double, 6, 3> Jxx;
  J.block<3, 6>(0, 0) = Jp3;
  J.block<3, 6>(3, 6) = Eigen::Matrix<double, 3, 6>::Random();
  Jxx << Jx3, Eigen::Matrix3d::Random();
  const Eigen::Matrix<double, 6, 1> r6 = Eigen::Matrix<double, 6, 1>::Random();
  Eigen::Matrix<double, 12, 12> H2 = J.transpose() * J;
  Eigen::Matrix<double, 12, 1> b2 = J.transpose() * r6;
  const Eigen::Matrix3d V2 = Jxx.transpose() * Jxx;
  const Eigen::Vector3d g2 = Jxx.transpose() * r6;
  const Eigen::Matrix<double, 12, 3> W2 = J.transpose() * Jxx;
  const Eigen::Matrix<double, 12, 12> H_ref = H2 - W2 * V2.inverse() * W2.transpose();
  const Eigen::Matrix<double, 12, 1> b_ref = b2 - W2 * V2.inverse() * g2;
  const Eigen::Matrix<double, 6, 3> Wa = W2.topRows<6>(), Wb = W2.bottomRows<6>();
  const double* Ws2[2] = {Wa.data(), Wb.data()};
  const int idx2[2] = {0, 1};
  CHECK(swba::EliminatePoint(V2.data(), g2.data(), Ws2, idx2, 2, 12, H2.data(), b2.data()) == 3);
  CHECK((H2 - H_ref).norm() < 1e-9 * H_ref.norm());
  CHECK((b2 - b_ref).norm() < 1e-9 * b_ref.norm());
}
