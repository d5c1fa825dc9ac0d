#pragma once
// Test-only ideal plant for closed-loop checks of the controller (not the simulator): a rigid
// platform in the paper's layout without slip or wheel inertia, M xdd = J(phi)^T tau (Eq. (5)),
// semi-implicit Euler.

#include <omniloc/data/platform.h>

#include <Eigen/Core>

namespace omniloc::controller::testing {

struct RigidPlant {
  double radius_m = 0.1, half_base_m = 0.25;
  Eigen::Vector3d inertia{45.0, 45.0, 1.8};  // (m, m, I_z)
  Eigen::Vector3d x = Eigen::Vector3d::Zero(), xd = Eigen::Vector3d::Zero();

  Eigen::Matrix<double, 4, 3> J() const {
    return data::paperJacobianWorld(radius_m, half_base_m, x.z());
  }
  // Wheel torques [N m] for dt_s.
  void step(const Eigen::Vector4d& tau_wheel_Nm, double dt_s) {
    xd += (J().transpose() * tau_wheel_Nm).cwiseQuotient(inertia) * dt_s;
    x += xd * dt_s;
  }
  Eigen::Vector4d wheelRates() const { return J() * xd; }
};

}  // namespace omniloc::controller::testing
