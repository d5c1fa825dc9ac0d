#pragma once
// The odometry formulas that omniloc/odometry/twist_solver.h (and the public slip window test)
// replaced, their arithmetic as on main before: the reference of the tests that show old and
// new agree (fusion's copy: legacy_fusion.h).

#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace omniloc::test::legacy {

// fusion/src/online_estimator.cpp maskedPinv: J_m^+ by FullPivLU, zero when not invertible.
inline Eigen::Matrix3Xd maskedPinvLu(const Eigen::MatrixX3d& J, uint32_t mask) {
  Eigen::MatrixX3d Jm = J;
  for (int i = 0; i < J.rows(); ++i)
    if (mask & (1u << i)) Jm.row(i).setZero();
  const Eigen::Matrix3d JtJ = Jm.transpose() * Jm;
  Eigen::FullPivLU<Eigen::Matrix3d> lu(JtJ);
  if (!lu.isInvertible()) return Eigen::Matrix3Xd::Zero(3, J.rows());
  return lu.inverse() * Jm.transpose();
}

// odometry/src/odometry.cpp MaskedFits::compute: J_m^+ by LDLT, valid when the smallest
// eigenvalue of J_m^T J_m exceeds 1e-9 tr(J^T J) (zero otherwise).
inline Eigen::Matrix3Xd maskedPinvLdlt(const Eigen::MatrixX3d& J, uint32_t mask, bool& ok) {
  Eigen::MatrixX3d Jm = J;
  for (int i = 0; i < J.rows(); ++i)
    if (mask & (1u << i)) Jm.row(i).setZero();
  const Eigen::Matrix3d JtJ = Jm.transpose() * Jm;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(JtJ);
  const Eigen::Matrix3d Jfull = J.transpose() * J;
  ok = eig.eigenvalues()(0) > 1e-9 * Jfull.trace();
  if (!ok) return Eigen::Matrix3Xd::Zero(3, J.rows());
  return JtJ.ldlt().solve(Jm.transpose());
}
// The same decision as fusion's: FullPivLU::isInvertible.
inline bool maskedInvertibleLu(const Eigen::MatrixX3d& J, uint32_t mask) {
  Eigen::MatrixX3d Jm = J;
  for (int i = 0; i < J.rows(); ++i)
    if (mask & (1u << i)) Jm.row(i).setZero();
  const Eigen::Matrix3d JtJ = Jm.transpose() * Jm;
  return Eigen::FullPivLU<Eigen::Matrix3d>(JtJ).isInvertible();
}

// fusion::odometryIncrements and live's LiveTracker::addEncoder: the increment covariance as
// var_q J^+ J^+T + var_r G G^T, G = J^+ diag(dtheta).
inline Eigen::Matrix3d incrementCovarianceFusion(const Eigen::Matrix3Xd& Jp, const Eigen::VectorXd& dtheta, double q,
                                                 double radius_sigma) {
  const double var_q = q * q / 6.0, var_r = radius_sigma * radius_sigma;
  const Eigen::Matrix3Xd G = Jp * dtheta.asDiagonal();
  return var_q * Jp * Jp.transpose() + var_r * G * G.transpose();
}
inline Eigen::Matrix3d incrementCovarianceLive(const Eigen::Matrix3Xd& Jp, const Eigen::VectorXd& dtheta, double q,
                                               double radius_sigma) {
  const Eigen::Matrix3Xd G = Jp * dtheta.asDiagonal();
  return (q * q / 6.0) * Jp * Jp.transpose() + radius_sigma * radius_sigma * G * G.transpose();
}
// sim/src/closed_loop.cpp: var_i = q^2/6 + (2k + 1) (sigma_r dtheta_i)^2, J^+ diag(var) J^+T (4 wheels, fixed size).
inline Eigen::Matrix3d incrementCovarianceClosedLoop(const Eigen::Matrix<double, 3, 4>& J_pinv, const Eigen::Vector4d& dtheta,
                                                     double q, double radius_sigma, double k_since_fix) {
  Eigen::Vector4d var;
  for (int i = 0; i < 4; ++i) var(i) = q * q / 6.0 + (2.0 * k_since_fix + 1.0) * std::pow(radius_sigma * dtheta(i), 2);
  return J_pinv * var.asDiagonal() * J_pinv.transpose();
}

}  // namespace omniloc::test::legacy
