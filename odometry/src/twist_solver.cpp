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

}  // namespace omniloc::odometry
