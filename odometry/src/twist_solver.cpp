#include <omniloc/odometry/twist_solver.h>

namespace omniloc::odometry {

Eigen::Matrix3d incrementCovariance(const Eigen::Ref<const Eigen::Matrix3Xd>& J_twist_wheels,
                                    const Eigen::Ref<const Eigen::VectorXd>& dtheta, double rad_per_count,
                                    double radius_sigma, double radius_scale) {
  // twist_solver.h: Q = sum_i (q^2/6 + s (sigma_r dtheta_i)^2) p_i p_i^T, p_i column i of J_m^+.
  const double var_q = rad_per_count * rad_per_count / 6.0;
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < J_twist_wheels.cols(); ++i) {
    const double e = radius_sigma * dtheta(i);
    const Eigen::Vector3d p = J_twist_wheels.col(i);
    Q.noalias() += (var_q + radius_scale * e * e) * p * p.transpose();
  }
  return Q;
}

}  // namespace omniloc::odometry
