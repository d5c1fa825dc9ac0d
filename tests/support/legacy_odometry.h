#pragma once
// The odometry formulas that omniloc/odometry/twist_solver.h (and the public slip window test)
// replaced, their arithmetic as on main before: the reference of the tests that show old and
// new agree (fusion's copy: legacy_fusion.h).

#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/slip.h>

#include <cmath>
#include <cstdint>
#include <deque>
#include <vector>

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

// live/src/live.cpp LiveTracker::addEncoder's slip window test (4 wheels): the residual vectors
// e = dtheta - J J^+ dtheta and the turns summed over the increments of the last window_s,
// var = q^2/6 + sigma_r^2 sum_i n_i^2 Theta_i^2, z = |n . S| / sigma, per-wheel level.
class LiveSlipWindow {
 public:
  LiveSlipWindow(const data::Platform& platform, double window_s, double radius_tolerance, double z_threshold)
      : kin_(platform.layout()), null_(odometry::nullVector(kin_.J_wheels_twist())), q_(platform.radPerCount()),
        window_s_(window_s), sr_(radius_tolerance), z_threshold_(z_threshold) {}
  void push(double t_s, const Eigen::VectorXd& dtheta) {
    const int n = static_cast<int>(dtheta.size());
    window_.push_back({t_s, kin_.residual(dtheta), dtheta});
    while (window_.front().t_s <= t_s - window_s_) window_.pop_front();
    Eigen::VectorXd S = Eigen::VectorXd::Zero(n), Theta = Eigen::VectorXd::Zero(n);
    for (const Step& w : window_) S += w.residual, Theta += w.dtheta;
    const double var = q_ * q_ / 6.0 + sr_ * sr_ * (null_.array().square() * Theta.array().square()).sum();
    z = std::abs(null_.dot(S)) / std::sqrt(var);
    residual_rad.assign(static_cast<size_t>(n), 0.0);
    level.assign(static_cast<size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) {
      residual_rad[static_cast<size_t>(i)] = S(i);
      level[static_cast<size_t>(i)] =
          std::abs(null_(i)) > 1e-9 ? std::abs(S(i)) / (z_threshold_ * std::sqrt(var) * std::abs(null_(i))) : 0.0;
    }
  }
  double z = 0;
  std::vector<double> residual_rad, level;

 private:
  struct Step {
    double t_s;
    Eigen::VectorXd residual, dtheta;
  };
  odometry::LeastSquaresKinematics kin_;
  Eigen::VectorXd null_;
  double q_, window_s_, sr_, z_threshold_;
  std::deque<Step> window_;
};

}  // namespace omniloc::test::legacy
