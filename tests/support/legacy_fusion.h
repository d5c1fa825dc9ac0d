#pragma once
// fusion::odometryIncrements as on main before omniloc/odometry/twist_solver.h (its masked
// pseudo-inverse by FullPivLU, its increment covariance inline): the reference of the tests that
// show old and new agree.

#include <omniloc/data/platform.h>
#include <omniloc/fusion/online_estimator.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>

#include <algorithm>
#include <map>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "support/legacy_odometry.h"

namespace omniloc::test::legacy {

inline std::vector<fusion::OdometryIncrement> odometryIncrements(const data::Platform& platform,
                                                                const odometry::OdometryResult& result,
                                                                const fusion::IncrementOptions& options) {
  const odometry::DecodedEncoders& d = result.decoded;
  const data::Trajectory& traj = result.trajectory;
  if (d.size() != traj.size() || d.dtheta.cols() != static_cast<Eigen::Index>(d.size()) || d.size() < 2)
    throw std::invalid_argument("odometryIncrements: decoded samples do not match the odometry trajectory");
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const int n = static_cast<int>(J.rows());
  const double q = platform.radPerCount();
  const double var_q = q * q / 6.0, var_r = options.radius_sigma * options.radius_sigma;
  std::map<uint32_t, Eigen::Matrix3Xd> pinv;
  auto P = [&](uint32_t mask) -> const Eigen::Matrix3Xd& {
    auto it = pinv.find(mask);
    if (it == pinv.end()) it = pinv.emplace(mask, maskedPinvLu(J, mask)).first;
    return it->second;
  };
  std::vector<fusion::OdometryIncrement> out;
  out.reserve(d.size() - 1);
  // Slip intervals padded by one detection window each side (their ends are placed within one
  // window, slip.h).
  const double pad_s = options.slip_margin_s;
  size_t slip_index = 0;
  for (size_t k = 1; k < d.size(); ++k) {
    const double t0 = traj.t_s[k - 1], t1 = traj.t_s[k];
    while (slip_index < result.slips.size() && result.slips[slip_index].t_end_s + pad_s < t0) ++slip_index;
    const odometry::SlipInterval* slip = nullptr;
    if (slip_index < result.slips.size() && result.slips[slip_index].t_start_s - pad_s < t1) slip = &result.slips[slip_index];
    const bool inside = slip && k >= slip->first && k <= slip->last;
    uint32_t mask = d.excluded[k];
    if (inside) mask |= 1u << slip->wheel;
    const Eigen::Matrix3Xd& Jp = P(mask);
    const Eigen::VectorXd dtheta = d.dtheta.col(static_cast<Eigen::Index>(k));
    fusion::OdometryIncrement inc;
    inc.t_s = t1;
    inc.xi_body = odometry::logRelative(traj.T_world_body[k - 1], traj.T_world_body[k]);
    const Eigen::Matrix3Xd G = Jp * dtheta.asDiagonal();
    inc.covariance = var_q * Jp * Jp.transpose() + var_r * G * G.transpose();
    if (slip) {
      // Leave-one-out spread Q_s around the increment used, each wheel weighted by
      // (p_h + 1/N) / 2 (hedged: in the margin the slip may not have been attributed yet).
      inc.covariance *= options.slip_inflation;
      double m = 1.0;
      if (options.slip_systematic) {
        const double lo = slip->t_start_s - pad_s, hi = slip->t_end_s + pad_s;
        const auto first = std::lower_bound(traj.t_s.begin(), traj.t_s.end(), lo);
        const auto last = std::upper_bound(traj.t_s.begin(), traj.t_s.end(), hi);
        m = std::max<double>(1.0, static_cast<double>(last - first));
      }
      const Eigen::Vector3d xi = Jp * dtheta;
      for (int h = 0; h < n; ++h) {
        const double p_h = h < static_cast<int>(slip->wheel_probability.size())
                               ? slip->wheel_probability[static_cast<size_t>(h)] : 1.0 / n;
        const Eigen::Vector3d dx = P(d.excluded[k] | (1u << h)) * dtheta - xi;
        inc.covariance += m * 0.5 * (p_h + 1.0 / n) * dx * dx.transpose();
      }
    }
    out.push_back(inc);
  }
  return out;
}

}  // namespace omniloc::test::legacy
