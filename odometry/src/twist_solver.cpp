#include <omniloc/odometry/twist_solver.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace omniloc::odometry {

MaskedTwistSolver::MaskedTwistSolver(const Eigen::MatrixX3d& J_wheels_twist) : J_(J_wheels_twist) {
  const Eigen::Matrix3d JtJ = J_.transpose() * J_;
  rank_floor_ = 1e-9 * JtJ.trace();
  if (J_.rows() <= 8) by_mask_.resize(size_t{1} << J_.rows());
}

MaskedTwistSolver::Fit& MaskedTwistSolver::fit(uint32_t mask) {
  Fit& f = by_mask_.empty() ? more_[mask] : by_mask_[mask];
  if (f.done) return f;
  Eigen::MatrixX3d Jm = J_;
  for (Eigen::Index i = 0; i < J_.rows(); ++i)
    if (mask & (1u << i)) Jm.row(i).setZero();
  const Eigen::Matrix3d JtJ = Jm.transpose() * Jm;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(JtJ);
  f.valid = eig.eigenvalues()(0) > rank_floor_;  // twist_solver.h: the one rank decision
  if (f.valid) f.P = JtJ.ldlt().solve(Jm.transpose());
  f.done = true;
  return f;
}

const Eigen::Matrix3Xd* MaskedTwistSolver::pinv(uint32_t mask) {
  const Fit& f = fit(mask);
  return f.valid ? &f.P : nullptr;
}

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
