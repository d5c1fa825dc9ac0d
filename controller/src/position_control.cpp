#include <omniloc/controller/position_control.h>

#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

Eigen::Vector3d poseError(const Eigen::Vector3d& x_d_world, const Eigen::Vector3d& x_world) {
  Eigen::Vector3d e = x_d_world - x_world;
  e.z() = std::remainder(e.z(), 2.0 * std::numbers::pi);  // [-pi, pi]
  if (e.z() == -std::numbers::pi) e.z() = std::numbers::pi;
  return e;
}

PositionController::PositionController(const data::Platform& platform, const PidGains& gains)
    : J_wheels_twist_(data::wheelJacobian(platform.layout())), gear_ratio_(platform.gear_ratio) {
  if (!std::isfinite(gear_ratio_) || !(gear_ratio_ > 0))
    throw std::invalid_argument(
        fmt::format("PositionController: gear_ratio must be > 0, got {}", gear_ratio_));
  pids_.assign(static_cast<size_t>(J_wheels_twist_.rows()), Pid(gains));
}

Eigen::MatrixX3d wheelJacobianWorld(const Eigen::MatrixX3d& J_wheels_twist, double phi_rad) {
  const double c = std::cos(phi_rad), s = std::sin(phi_rad);
  Eigen::Matrix3d R_body_world;  // R(phi)^T
  R_body_world << c, s, 0, -s, c, 0, 0, 0, 1;
  return J_wheels_twist * R_body_world;
}

Eigen::MatrixX3d PositionController::J_wheels_world(double phi_rad) const {
  return wheelJacobianWorld(J_wheels_twist_, phi_rad);
}

Eigen::VectorXd PositionController::motorAngleIncrements(const Eigen::Vector3d& x_d_world,
                                                         const Eigen::Vector3d& x_world) const {
  // Eq. (3): D J (x_d - x).
  return gear_ratio_ * (J_wheels_world(x_world.z()) * poseError(x_d_world, x_world));
}

Eigen::VectorXd PositionController::update(const Eigen::Vector3d& x_d_world,
                                           const Eigen::Vector3d& xd_d_world,
                                           const Eigen::Vector3d& x_world,
                                           const Eigen::Vector3d& xd_world, double dt_s) {
  const Eigen::MatrixX3d DJ = gear_ratio_ * J_wheels_world(x_world.z());
  const Eigen::VectorXd e = DJ * poseError(x_d_world, x_world);
  const Eigen::VectorXd e_rate = DJ * (xd_d_world - xd_world);
  Eigen::VectorXd tau(e.size());
  for (Eigen::Index i = 0; i < e.size(); ++i)  // Eq. (4)
    tau(i) = pids_[static_cast<size_t>(i)].update(e(i), e_rate(i), dt_s);
  return tau;
}

void PositionController::reset() {
  for (Pid& p : pids_) p.reset();
}

}  // namespace omniloc::controller
