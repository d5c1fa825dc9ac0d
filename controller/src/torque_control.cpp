#include <omniloc/controller/position_control.h>
#include <omniloc/controller/torque_control.h>

#include <algorithm>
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

ForceLimit parseForceLimit(std::string_view name) {
  if (name == "shared") return ForceLimit::kShared;
  if (name == "per-allocation") return ForceLimit::kPerAllocation;
  throw std::invalid_argument(
      fmt::format("unknown force limit \"{}\" (shared, per-allocation)", name));
}

std::string_view forceLimitName(ForceLimit limit) {
  return limit == ForceLimit::kShared ? "shared" : "per-allocation";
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
  const double u_max = config_.max_utilisation;
  if (u_max > 0 && config_.force_limit == ForceLimit::kShared) {
    if (!f_d.allFinite() || !std::isfinite(x_world.z()))
      throw std::invalid_argument("TorqueController: force or heading not finite");
    Eigen::Vector4d tau0 = allocator_.leastNorm(f_d, x_world.z());
    const double peak0 = peakUtilisation(tau0, capacity_Nm_);
    if (peak0 > u_max) tau0 *= u_max / peak0;  // inf (a driven wheel without load): no force
    AllocationResult r = allocator_.distribute(config_.allocation, tau0, normal_N_, config_.mu,
                                               config_.alpha_limit_Nm);
    double lo = 0.0, hi = 0.0;
    if (r.alpha_Nm != 0 && allocator_.admissibleAlpha(tau0, capacity_Nm_, u_max, &lo, &hi)) {
      const double alpha = std::clamp(r.alpha_Nm, std::min(lo, 0.0), std::max(hi, 0.0));
      if (alpha != r.alpha_Nm) {
        r.alpha_Nm = alpha;
        r.tau_Nm = tau0 + alpha * allocator_.nullVector();
      }
    }
    return r;
  }
  AllocationResult r = allocator_.allocate(config_.allocation, f_d, x_world.z(), normal_N_,
                                           config_.mu, config_.alpha_limit_Nm);
  if (u_max > 0) {  // per-allocation
    const double peak = peakUtilisation(r.tau_Nm, capacity_Nm_);
    if (peak > u_max) {
      const double s = u_max / peak;
      r.tau_Nm *= s;
      r.alpha_Nm *= s;
    }
  }
  return r;
}

}  // namespace omniloc::controller
