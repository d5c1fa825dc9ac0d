#include <omniloc/controller/position_control.h>
#include <omniloc/controller/torque_control.h>

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

Eigen::Vector3d forceCommand(const ForceGains& g, const ReferenceSample& ref,
                             const Eigen::Vector3d& x_world, const Eigen::Vector3d& xd_world) {
  // Eq. (6): f_d = M xdd_d + kv (xd_d - xd) + kp (x_d - x).
  return g.inertia.cwiseProduct(ref.xdd_world) + g.kv.cwiseProduct(ref.xd_world - xd_world) +
         g.kp.cwiseProduct(poseError(ref.x_world, x_world));
}

TorqueController::TorqueController(const std::vector<data::WheelGeometry>& wheels,
                                   const TorqueControlConfig& config)
    : allocator_(wheels), config_(config) {
  const ForceGains& g = config.gains;
  for (const Eigen::Vector3d* v : {&g.inertia, &g.kp, &g.kv})
    if (!v->allFinite() || v->minCoeff() < 0)
      throw std::invalid_argument("TorqueController: gains and inertia must be finite and >= 0");
  if (!std::isfinite(config.mu) || !(config.mu > 0))
    throw std::invalid_argument(fmt::format("TorqueController: mu must be > 0, got {}", config.mu));
  if (!std::isfinite(config.alpha_limit_Nm) || !(config.alpha_limit_Nm > 0))
    throw std::invalid_argument(
        fmt::format("TorqueController: alpha limit must be > 0, got {}", config.alpha_limit_Nm));
  if (!std::isfinite(config.max_utilisation) || config.max_utilisation < 0)
    throw std::invalid_argument(
        fmt::format("TorqueController: max utilisation must be >= 0, got {}", config.max_utilisation));
}

void TorqueController::setNormalLoads(const Eigen::Vector4d& normal_N) {
  capacity_Nm_ = allocator_.frictionCapacity(normal_N, config_.mu);  // validates
  normal_N_ = normal_N;
  has_loads_ = true;
}

AllocationResult TorqueController::step(const ReferenceSample& reference,
                                        const Eigen::Vector3d& x_world,
                                        const Eigen::Vector3d& xd_world) const {
  if (!has_loads_ && (config_.allocation != Allocation::kLeastNorm || config_.max_utilisation > 0))
    throw std::logic_error(fmt::format("TorqueController: allocation {} needs setNormalLoads()",
                                       allocationName(config_.allocation)));
  const Eigen::Vector3d f_d = forceCommand(config_.gains, reference, x_world, xd_world);
  AllocationResult r = allocator_.allocate(config_.allocation, f_d, x_world.z(), normal_N_,
                                           config_.mu, config_.alpha_limit_Nm);
  if (config_.max_utilisation > 0) {
    const double peak = peakUtilisation(r.tau_Nm, capacity_Nm_);
    if (peak > config_.max_utilisation) {
      const double s = config_.max_utilisation / peak;
      r.tau_Nm *= s;
      r.alpha_Nm *= s;
    }
  }
  return r;
}

}  // namespace omniloc::controller
