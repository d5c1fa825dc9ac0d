#include <omniloc/odometry/integrator.h>

#include <omniloc/odometry/travel_model.h>

#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/kinematics.h>

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <mrpt/poses/CPose2D.h>

namespace omniloc::odometry {

using mrpt::math::TPose2D;

Eigen::Vector3d logRelative(const TPose2D& a, const TPose2D& b) {
  return se2::log(se2::between(toSe2(a), toSe2(b)));
}

TPose2D composeArc(const TPose2D& T_world_body, const Eigen::Vector3d& xi_body) {
  return toTPose(se2::compose(toSe2(T_world_body), se2::exp(xi_body)));
}

void composeArcJacobians(const TPose2D& T_world_body, const Eigen::Vector3d& xi_body,
                         Eigen::Matrix3d& J_out_pose, Eigen::Matrix3d& J_out_xi) {
  se2::composeExpJacobians(toSe2(T_world_body), xi_body, J_out_pose, J_out_xi);
}

ArcIntegrator::ArcIntegrator(const TPose2D& start)
    : x_(start.x), y_(start.y), phi_(start.phi), c_(std::cos(start.phi)), s_(std::sin(start.phi)) {}

data::Trajectory deadReckon(const data::Platform& platform, const data::EncoderLog& log) {
  const LeastSquaresKinematics kin(platform.layout());
  Eigen::MatrixXd dtheta = wheelIncrements(log, platform);
  TravelModel(platform).applyAll(log.t_encoder_s, dtheta);
  data::Trajectory traj;
  traj.t_s = log.t_encoder_s;
  traj.T_world_body.resize(log.size());
  TPose2D pose(0, 0, 0);
  for (size_t k = 0; k < log.size(); ++k) {
    if (k > 0) pose = composeArc(pose, kin.bodyIncrement(dtheta.col(static_cast<Eigen::Index>(k))));
    traj.T_world_body[k] = pose;
  }
  return traj;
}

data::Trajectory anchorAt(const data::Trajectory& odometry, double t_anchor_s,
                          const TPose2D& T_world_anchor) {
  TPose2D T_odo_anchor;
  if (!data::interpolate(odometry, t_anchor_s, T_odo_anchor))
    throw std::invalid_argument(fmt::format(
        "anchor time {:.6f} s lies outside the odometry [{:.6f}, {:.6f}] s", t_anchor_s,
        odometry.t_s.empty() ? 0.0 : odometry.t_s.front(), odometry.t_s.empty() ? 0.0 : odometry.t_s.back()));
  mrpt::poses::CPose2D inv(T_odo_anchor);
  inv.inverse();
  const mrpt::poses::CPose2D T_world_odo = mrpt::poses::CPose2D(T_world_anchor) + inv;
  data::Trajectory out = odometry;
  for (TPose2D& p : out.T_world_body) {
    const double phi = p.phi;  // keep the heading unwrapped
    p = (T_world_odo + mrpt::poses::CPose2D(p)).asTPose();
    p.phi = phi + T_world_odo.phi();
  }
  return out;
}

}  // namespace omniloc::odometry
