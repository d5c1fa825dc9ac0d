#pragma once
// Position control, Eq. (3) and Eq. (4).
// Eq. (3): motor angle increments dtheta_motor = D J(phi) (x_d - x), D = diag(g) (gear ratio
// g, motor revolutions per wheel revolution), J(phi) = J_wheels_twist R(phi)^T the wheel-angle
// Jacobian for world-frame increments (the paper's layout: data::paperJacobianWorld), taken at
// the present heading phi. x = (x [m], y [m], phi [rad]) in the world frame; the heading error
// is wrapped to (-pi, pi].
// Eq. (4): each motor runs a PID on its angle error, with rate D J(phi) (xd_d - xd).

#include <omniloc/controller/pid.h>
#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <vector>

namespace omniloc::controller {

// x_d - x with the heading difference wrapped to (-pi, pi].
Eigen::Vector3d poseError(const Eigen::Vector3d& x_d_world, const Eigen::Vector3d& x_world);

// J(phi) = J_wheels_twist R(phi)^T: wheel angles [rad] per world increment at heading phi_rad.
Eigen::MatrixX3d wheelJacobianWorld(const Eigen::MatrixX3d& J_wheels_twist, double phi_rad);

class PositionController {
 public:
  // Throws std::invalid_argument for a gear ratio <= 0 or invalid gains (see Pid).
  PositionController(const data::Platform& platform, const PidGains& gains);

  int wheelCount() const { return static_cast<int>(J_wheels_twist_.rows()); }
  // J(phi) = J_wheels_twist R(phi)^T: wheel angles [rad] per world increment.
  Eigen::MatrixX3d J_wheels_world(double phi_rad) const;
  // Eq. (3): motor angle increments [rad] that bring x to x_d.
  Eigen::VectorXd motorAngleIncrements(const Eigen::Vector3d& x_d_world,
                                       const Eigen::Vector3d& x_world) const;
  // Eq. (3) + (4): one servo step of length dt_s; motor torques [N m] (limited).
  Eigen::VectorXd update(const Eigen::Vector3d& x_d_world, const Eigen::Vector3d& xd_d_world,
                         const Eigen::Vector3d& x_world, const Eigen::Vector3d& xd_world,
                         double dt_s);
  void reset();
  const Pid& pid(int wheel) const { return pids_.at(static_cast<size_t>(wheel)); }

 private:
  Eigen::MatrixX3d J_wheels_twist_;
  double gear_ratio_;
  std::vector<Pid> pids_;
};

}  // namespace omniloc::controller
