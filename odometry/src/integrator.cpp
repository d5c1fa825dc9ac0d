#include <omniloc/odometry/integrator.h>

#include <omniloc/odometry/travel_model.h>

#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/kinematics.h>

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <mrpt/math/wrap2pi.h>
#include <mrpt/poses/CPose2D.h>

namespace omniloc::odometry {

using mrpt::math::TPose2D;

Eigen::Vector3d logRelative(const TPose2D& a, const TPose2D& b) {
  const double c = std::cos(a.phi), s = std::sin(a.phi);
  const double dx = c * (b.x - a.x) + s * (b.y - a.y), dy = -s * (b.x - a.x) + c * (b.y - a.y);
  const double th = mrpt::math::wrapToPi(b.phi - a.phi);
  double sa = 1, ca = 0.5 * th;  // sin(th)/th, (1 - cos(th))/th
  if (std::abs(th) > 1e-6) sa = std::sin(th) / th, ca = (1 - std::cos(th)) / th;
  const double k = 1.0 / (sa * sa + ca * ca);  // V(th)^-1 = V^T / det V
  return {k * (sa * dx + ca * dy), k * (-ca * dx + sa * dy), th};
}

TPose2D composeArc(const TPose2D& T_world_body, const Eigen::Vector3d& xi_body) {
  const double a = xi_body.z();
  double s_over_a, one_minus_c_over_a;
  if (std::abs(a) < 1e-4) {  // Taylor series, error below 1e-17
    const double a2 = a * a;
    s_over_a = 1.0 - a2 / 6.0 + a2 * a2 / 120.0;
    one_minus_c_over_a = a / 2.0 - a * a2 / 24.0;
  } else {
    s_over_a = std::sin(a) / a;
    one_minus_c_over_a = (1.0 - std::cos(a)) / a;
  }
  const double dx = s_over_a * xi_body.x() - one_minus_c_over_a * xi_body.y();
  const double dy = one_minus_c_over_a * xi_body.x() + s_over_a * xi_body.y();
  const double c = std::cos(T_world_body.phi), s = std::sin(T_world_body.phi);
  return TPose2D(T_world_body.x + c * dx - s * dy, T_world_body.y + s * dx + c * dy,
                 T_world_body.phi + a);
}

void composeArcJacobians(const TPose2D& T_world_body, const Eigen::Vector3d& xi_body,
                         Eigen::Matrix3d& J_out_pose, Eigen::Matrix3d& J_out_xi) {
  const double a = xi_body.z(), u = xi_body.x(), v = xi_body.y();
  double S, C, dS, dC;  // sin(a)/a, (1-cos(a))/a and their derivatives
  if (std::abs(a) < 1e-2) {  // series, truncation below 1e-18
    const double a2 = a * a;
    S = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0));
    C = a / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)));
    dS = -a / 3.0 * (1.0 - a2 / 10.0 * (1.0 - a2 / 28.0));
    dC = 0.5 * (1.0 - a2 / 4.0 * (1.0 - a2 / 18.0 * (1.0 - a2 / 40.0)));
  } else {
    const double sa = std::sin(a), ca = std::cos(a);
    S = sa / a;
    C = (1.0 - ca) / a;
    dS = (a * ca - sa) / (a * a);
    dC = (a * sa - (1.0 - ca)) / (a * a);
  }
  const double bx = S * u - C * v, by = C * u + S * v;
  const double c = std::cos(T_world_body.phi), s = std::sin(T_world_body.phi);
  J_out_pose << 1, 0, -(s * bx + c * by), 0, 1, c * bx - s * by, 0, 0, 1;
  // d(b)/d(u, v, a), then rotate by R(phi).
  const double bxa = dS * u - dC * v, bya = dC * u + dS * v;
  J_out_xi << c * S - s * C, -c * C - s * S, c * bxa - s * bya,
              s * S + c * C, -s * C + c * S, s * bxa + c * bya,
              0, 0, 1;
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
