#pragma once
// Least-squares body motion from N >= 3 wheel angle increments.
// With J = J_wheels_twist (N x 3, data::wheelJacobian), the body increment is
//   xi = J^+ dtheta,  J^+ = (J^T J)^-1 J^T,
// and the residual e = dtheta - J J^+ dtheta lies in the null space of J^T (for the paper's
// layout n = [1,-1,1,-1]/2); it is zero for any rigid motion and measures slip.

#include <omniloc/data/platform.h>

#include <Eigen/Core>

namespace omniloc::odometry {

class LeastSquaresKinematics {
 public:
  explicit LeastSquaresKinematics(const std::vector<data::WheelGeometry>& wheels);

  // Body increment (dx, dy, dphi) [m, m, rad] from wheel angle increments [rad].
  Eigen::Vector3d bodyIncrement(const Eigen::VectorXd& dtheta) const { return J_twist_wheels_ * dtheta; }
  Eigen::VectorXd residual(const Eigen::VectorXd& dtheta) const;

  const Eigen::MatrixX3d& J_wheels_twist() const { return J_wheels_twist_; }
  const Eigen::Matrix3Xd& J_twist_wheels() const { return J_twist_wheels_; }

 private:
  Eigen::MatrixX3d J_wheels_twist_;
  Eigen::Matrix3Xd J_twist_wheels_;
};

}  // namespace omniloc::odometry
