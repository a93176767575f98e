#include "ceres_ba.hpp"

namespace swba::bench {

namespace {
SE3 ToSe3(const double* x) {
  return SE3(SO3::FromQuaternion(Quat(x[3], x[0], x[1], x[2])), Vec3(x[4], x[5], x[6]));
}
void FromSe3(const SE3& T, double* x) {
  const Quat& q = T.rotation().quaternion();
  x[0] = q.x();
  x[1] = q.y();
  x[2] = q.z();
  x[3] = q.w();
  x[4] = T.translation().x();
  x[5] = T.translation().y();
  x[6] = T.translation().z();
}
}  // namespace

bool LeftSe3Manifold::Plus(const double* x, const double* delta, double* out) const {
  Vec6 d;
  for (int i = 0; i < 6; ++i) d(i) = delta[i];
  FromSe3(SE3::Exp(d) * ToSe3(x), out);
  return true;
}
bool LeftSe3Manifold::PlusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.topRows<6>().setIdentity();
  return true;
}
bool LeftSe3Manifold::Minus(const double* y, const double* x, double* out) const {
  const Vec6 d = (ToSe3(y) * ToSe3(x).Inverse()).Log();
  for (int i = 0; i < 6; ++i) out[i] = d(i);
  return true;
}
bool LeftSe3Manifold::MinusJacobian(const double*, double* jacobian) const {
  Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> J(jacobian);
  J.setZero();
  J.leftCols<6>().setIdentity();
  return true;
}

bool StereoReprojectionCost::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  const SE3 T = ToSe3(parameters[0]);
  const Vec3 X(parameters[1][0], parameters[1][1], parameters[1][2]);
  Vec3 uvu;
  Mat36 Jp;
  Mat3 Jx;
  if (!cam_.ProjectWorld(T, X, &uvu, &Jp, &Jx).ok()) return false;
  const Vec3 r = uvu - z_;
  for (int i = 0; i < 3; ++i) residuals[i] = r(i);
  if (jacobians != nullptr) {
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 7, Eigen::RowMajor>> J(jacobians[0]);
      J.leftCols<6>() = Jp;
      J.col(6).setZero();
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
      J = Jx;
    }
  }
  return true;
}

CeresProblem::CeresProblem(const synth::Problem& p, double huber) {
  poses.resize(7 * p.poses.size());
  landmarks.resize(3 * p.landmarks.size());
  for (std::size_t i = 0; i < p.poses.size(); ++i) FromSe3(p.poses[i], &poses[7 * i]);
  for (std::size_t j = 0; j < p.landmarks.size(); ++j)
    for (int k = 0; k < 3; ++k) landmarks[3 * j + static_cast<std::size_t>(k)] = p.landmarks[j](k);
  poses0 = poses;
  landmarks0 = landmarks;
  for (const BaObservation& o : p.observations) {
    if (!o.active) continue;
    ceres::LossFunction* loss = huber > 0.0 ? new ceres::HuberLoss(huber) : nullptr;
    problem.AddResidualBlock(new StereoReprojectionCost(p.camera, o.z), loss, &poses[7 * o.pose],
                             &landmarks[3 * o.landmark]);
  }
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!problem.HasParameterBlock(&poses[7 * i])) continue;
    problem.SetManifold(&poses[7 * i], new LeftSe3Manifold);
    if (p.fixed[i]) problem.SetParameterBlockConstant(&poses[7 * i]);
  }
}

void CeresProblem::Reset() {
  poses = poses0;
  landmarks = landmarks0;
}

double CeresProblem::Cost() {
  double cost = 0.0;
  problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
  return cost;
}

void CeresProblem::CopyOut(synth::Problem* p) const {
  for (std::size_t i = 0; i < p->poses.size(); ++i) p->poses[i] = ToSe3(&poses[7 * i]);
  for (std::size_t j = 0; j < p->landmarks.size(); ++j)
    p->landmarks[j] = Vec3(landmarks[3 * j], landmarks[3 * j + 1], landmarks[3 * j + 2]);
}

}  // namespace swba::bench
