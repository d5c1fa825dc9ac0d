#pragma once
// Torque control, Eq. (6)-(7) and (11)-(13), in the world frame.
// Eq. (6): f_d = M xdd_d + Kv (xd_d - xd) + Kp (x_d - x), M = diag(m, m, I_z), Kv, Kp
// diagonal; x = (x [m], y [m], phi [rad]), the heading error wrapped to (-pi, pi];
// f_d = (fx [N], fy [N], mz [N m]).
// One control step: reference sample and estimate in, f_d, then the wheel torques of the
// chosen allocation (allocation.h) out.

#include <omniloc/controller/allocation.h>
#include <omniloc/controller/trajectory.h>

#include <Eigen/Core>
#include <string_view>

namespace omniloc::controller {

struct ForceGains {
  Eigen::Vector3d inertia = Eigen::Vector3d::Zero();  // (m [kg], m [kg], I_z [kg m^2])
  Eigen::Vector3d kp = Eigen::Vector3d::Zero();       // [N/m, N/m, N m/rad]
  Eigen::Vector3d kv = Eigen::Vector3d::Zero();       // [N s/m, N s/m, N m s/rad]
};

// Eq. (6).
Eigen::Vector3d forceCommand(const ForceGains& gains, const ReferenceSample& reference,
                             const Eigen::Vector3d& x_world, const Eigen::Vector3d& xd_world);

// Which force the traction limit admits when it binds.
// - shared: decided once from the least-norm allocation (the force scaled, direction kept, until
//   least-norm's planned peak utilisation equals the limit); every allocation then distributes
//   that SAME force, its alpha clipped to the interval that keeps every wheel within the limit
//   (it contains alpha = 0; min-max's alpha always lies in it). Allocations compare at equal
//   force; a wheel without load that least-norm would drive admits no force at all.
// - per-allocation: each allocation's own torques are scaled until their planned peak equals
//   the limit, so min-max (lower peak for the same force) admits more force.
enum class ForceLimit { kShared, kPerAllocation };
// "shared", "per-allocation"; throws std::invalid_argument otherwise.
ForceLimit parseForceLimit(std::string_view name);
std::string_view forceLimitName(ForceLimit limit);

struct TorqueControlConfig {
  ForceGains gains;
  Allocation allocation = Allocation::kLeastNorm;
  double mu = 0.5;              // friction coefficient (minmax)
  double alpha_limit_Nm = 1.0;  // bound on the paper's alpha
  // Traction limit (0 = off): when the allocated torques would use more than this fraction of
  // a wheel's friction capacity r mu N_i (the loads of setNormalLoads), the force command is
  // scaled down, direction kept, until the peak utilisation equals it (force_limit says whose).
  double max_utilisation = 0.0;
  ForceLimit force_limit = ForceLimit::kShared;
};

class TorqueController {
 public:
  // Throws std::invalid_argument for negative or non-finite gains, mu <= 0, alpha limit <= 0
  // or a layout TorqueAllocator rejects.
  TorqueController(const std::vector<data::WheelGeometry>& wheels,
                   const TorqueControlConfig& config);

  // Wheel normal loads [N] used by paper and minmax, >= 0, at most one zero (see statics.h).
  void setNormalLoads(const Eigen::Vector4d& normal_N);
  // Eq. (6) then Eq. (11)/(13) (and the traction limit): wheel torques for the estimate
  // (x_world, xd_world). Throws std::logic_error for paper / minmax, or a traction limit,
  // before setNormalLoads.
  AllocationResult step(const ReferenceSample& reference, const Eigen::Vector3d& x_world,
                        const Eigen::Vector3d& xd_world) const;
  const TorqueAllocator& allocator() const { return allocator_; }
  // r_i mu N_i of the loads of setNormalLoads [N m] (zero before).
  const Eigen::Vector4d& capacity_Nm() const { return capacity_Nm_; }

 private:
  TorqueAllocator allocator_;
  TorqueControlConfig config_;
  Eigen::Vector4d normal_N_ = Eigen::Vector4d::Zero();
  Eigen::Vector4d capacity_Nm_ = Eigen::Vector4d::Zero();
  bool has_loads_ = false;
};

}  // namespace omniloc::controller
