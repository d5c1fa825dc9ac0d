#include <omniloc/odometry/kinematics.h>

#include <Eigen/Cholesky>

namespace omniloc::odometry {

LeastSquaresKinematics::LeastSquaresKinematics(const std::vector<data::WheelGeometry>& wheels)
    : J_wheels_twist_(data::wheelJacobian(wheels)) {
  const Eigen::Matrix3d JtJ = J_wheels_twist_.transpose() * J_wheels_twist_;
  J_twist_wheels_ = JtJ.ldlt().solve(J_wheels_twist_.transpose());
}

Eigen::VectorXd LeastSquaresKinematics::residual(const Eigen::VectorXd& dtheta) const {
  return dtheta - J_wheels_twist_ * (J_twist_wheels_ * dtheta);
}

}  // namespace omniloc::odometry
