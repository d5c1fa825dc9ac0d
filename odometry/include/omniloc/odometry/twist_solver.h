#pragma once
// Body increment from a subset of the wheels, and the covariance of one increment.
//
// With J = J_wheels_twist (N x 3, data::wheelJacobian) and a wheel mask m (bit i set: wheel i
// left out, e.g. a decoding glitch or the slipping wheel), J_m is J with the masked rows zeroed:
//   xi = J_m^+ dtheta,  J_m^+ = (J_m^T J_m)^-1 J_m^T  (3 x N, zero columns for masked wheels),
// the least-squares fit to the remaining wheels (odometry.h). The remaining wheels determine the
// twist when lambda_min(J_m^T J_m) > 1e-9 tr(J^T J): the one rank decision of odometry and
// fusion (a masked layout is either full rank, lambda_min ~ tr / N, or rank deficient,
// lambda_min ~ 1e-16 tr by rounding).
//
// Per-step covariance of xi (odometry.h's noise model): white quantisation w_i ~ N(0, q^2/6) on
// each wheel increment (q = rad per count) and the relative radius error eps_i ~ N(0, sigma_r^2)
// entering as eps_i dtheta_i, with a scale s on its variance:
//   Q = J_m^+ diag(q^2/6 + s (sigma_r dtheta_i)^2) J_m^+T
//     = (q^2/6) J_m^+ J_m^+T + s sigma_r^2 G G^T,  G = J_m^+ diag(dtheta).
// s = 1: the radius error white per increment (fusion::odometryIncrements, live). The closed
// loop's k-th increment since the last camera fix takes s = 2k + 1, so that K increments sum to
// (sigma_r K dtheta)^2, a systematic error growing with distance (sim/src/closed_loop.cpp).

#include <cmath>
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Core>

namespace omniloc::odometry {

class MaskedTwistSolver {
 public:
  explicit MaskedTwistSolver(const Eigen::MatrixX3d& J_wheels_twist);

  // J_m^+ (3 x N, column i multiplies dtheta_i), or nullptr when the wheels not in `mask` do
  // not determine the twist. Computed once per mask; the pointer stays valid for the solver's life.
  const Eigen::Matrix3Xd* pinv(uint32_t mask);

 private:
  struct Fit {
    bool done = false, valid = false;
    Eigen::Matrix3Xd P;
  };
  Fit& fit(uint32_t mask);

  Eigen::MatrixX3d J_;
  double rank_floor_;             // 1e-9 tr(J^T J)
  std::vector<Fit> by_mask_;      // N <= 8: indexed by mask
  std::map<uint32_t, Fit> more_;  // N > 8
};

// Q above for J_twist_wheels = J_m^+ (3 x N) and the wheel increments dtheta [rad]. A template
// so that fixed sizes (the closed loop's 3 x 4) keep their arithmetic: the same bits as before.
template <typename JacobianT, typename VectorT>
Eigen::Matrix3d incrementCovariance(const Eigen::MatrixBase<JacobianT>& J_twist_wheels,
                                    const Eigen::MatrixBase<VectorT>& dtheta, double rad_per_count,
                                    double radius_sigma, double radius_scale = 1.0) {
  Eigen::Matrix<double, VectorT::RowsAtCompileTime, 1, 0, VectorT::MaxRowsAtCompileTime, 1> var(dtheta.size());
  for (Eigen::Index i = 0; i < dtheta.size(); ++i)
    var(i) = rad_per_count * rad_per_count / 6.0 + radius_scale * std::pow(radius_sigma * dtheta(i), 2);
  return J_twist_wheels * var.asDiagonal() * J_twist_wheels.transpose();
}

}  // namespace omniloc::odometry
