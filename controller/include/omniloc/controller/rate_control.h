#pragma once
// Wheel-rate set-points for a robot whose own servos close Eq. (4).
//
// Eq. (3) in rate form: the world twist that follows the reference and pulls the estimate onto
// it, v_world = xd_d + gain (x_d - x_hat) (heading error wrapped, poseError), mapped to wheel
// angular velocities through the (calibrated) Jacobian at the estimated heading,
//   dtheta/dt = J(phi_hat) v_world,  J(phi) = J_wheels_twist R(phi)^T  [rad/s at the wheel].
// The gain [1/s] is the bandwidth of the pose loop; the robot's wheel servos must be faster.

#include <omniloc/controller/trajectory.h>
#include <omniloc/data/platform.h>

#include <Eigen/Core>

namespace omniloc::controller {

class WheelRateController {
 public:
  // Throws std::invalid_argument unless gain_per_s is finite and >= 0.
  WheelRateController(const data::Platform& platform, double gain_per_s);
  int wheelCount() const { return static_cast<int>(J_wheels_twist_.rows()); }
  // v_world = xd_d + gain (x_d - x_hat).
  Eigen::Vector3d worldTwist(const ReferenceSample& reference, const Eigen::Vector3d& x_hat_world) const;
  // dtheta/dt [rad/s] of every wheel for the world twist at heading phi_rad.
  Eigen::VectorXd wheelRates(const Eigen::Vector3d& v_world, double phi_rad) const;
  Eigen::VectorXd wheelRates(const ReferenceSample& reference, const Eigen::Vector3d& x_hat_world) const {
    return wheelRates(worldTwist(reference, x_hat_world), x_hat_world.z());
  }
  double gain_per_s() const { return gain_per_s_; }

 private:
  Eigen::MatrixX3d J_wheels_twist_;
  double gain_per_s_;
};

}  // namespace omniloc::controller
