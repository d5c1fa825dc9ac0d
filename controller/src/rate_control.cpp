#include <omniloc/controller/position_control.h>
#include <omniloc/controller/rate_control.h>

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

WheelRateController::WheelRateController(const data::Platform& platform, double gain_per_s)
    : J_wheels_twist_(data::wheelJacobian(platform.layout())), gain_per_s_(gain_per_s) {
  if (!std::isfinite(gain_per_s) || gain_per_s < 0)
    throw std::invalid_argument(fmt::format("WheelRateController: gain must be finite and >= 0, got {}", gain_per_s));
}

Eigen::Vector3d WheelRateController::worldTwist(const ReferenceSample& ref, const Eigen::Vector3d& x_hat) const {
  return ref.xd_world + gain_per_s_ * poseError(ref.x_world, x_hat);
}

Eigen::VectorXd WheelRateController::wheelRates(const Eigen::Vector3d& v_world, double phi_rad) const {
  return wheelJacobianWorld(J_wheels_twist_, phi_rad) * v_world;
}

}  // namespace omniloc::controller
