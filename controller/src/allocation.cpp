#include <omniloc/controller/allocation.h>

#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <utility>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {
namespace {

// Loads / capacities: finite, >= 0, at most one wheel at zero (a lifted wheel).
void checkLoads(const Eigen::Vector4d& v, const char* what) {
  int zeros = 0;
  for (int i = 0; i < 4; ++i) {
    if (!std::isfinite(v(i)) || v(i) < 0)
      throw std::invalid_argument(fmt::format(
          "torque allocation: {} of wheel {} must be finite and >= 0, got {}", what, i + 1, v(i)));
    zeros += v(i) == 0;
  }
  if (zeros > 1)
    throw std::invalid_argument(fmt::format(
        "torque allocation: {} is zero on {} wheels (at most one may lift)", what, zeros));
}

double maxAbs(const Eigen::Vector4d& p, const Eigen::Vector4d& q, double alpha) {
  return (p + alpha * q).cwiseAbs().maxCoeff();
}

}  // namespace

Allocation parseAllocation(std::string_view name) {
  if (name == "least-norm") return Allocation::kLeastNorm;
  if (name == "paper") return Allocation::kPaper;
  if (name == "minmax") return Allocation::kMinMax;
  throw std::invalid_argument(
      fmt::format("unknown allocation \"{}\" (least-norm, paper, minmax)", name));
}

std::string_view allocationName(Allocation allocation) {
  switch (allocation) {
    case Allocation::kLeastNorm:
      return "least-norm";
    case Allocation::kPaper:
      return "paper";
    case Allocation::kMinMax:
      return "minmax";
  }
  return "?";
}

double paperCriterion(const Eigen::Vector4d& tau_Nm, const Eigen::Vector4d& normal_N) {
  const double norm = tau_Nm.norm();
  if (norm == 0) return 0.0;
  return normal_N.dot(tau_Nm) / (normal_N.sum() * norm);
}

double peakUtilisation(const Eigen::Vector4d& tau_Nm, const Eigen::Vector4d& capacity_Nm) {
  double peak = 0.0;
  for (int i = 0; i < 4; ++i) {
    const double t = std::abs(tau_Nm(i));
    if (t == 0) continue;  // no torque: no utilisation, also on a wheel without capacity
    peak = std::max(peak, t / capacity_Nm(i));
  }
  return peak;
}

TorqueAllocator::TorqueAllocator(const std::vector<data::WheelGeometry>& wheels) {
  if (wheels.size() != 4)
    throw std::invalid_argument(fmt::format(
        "TorqueAllocator: needs exactly 4 wheels (one redundancy), got {}", wheels.size()));
  J_b_ = data::wheelJacobian(wheels);
  const Eigen::Matrix3d JtJ = J_b_.transpose() * J_b_;
  Eigen::FullPivLU<Eigen::Matrix<double, 4, 3>> lu(J_b_);
  if (lu.rank() < 3)
    throw std::invalid_argument("TorqueAllocator: wheel layout does not span all three axes");
  J_pinvT_b_ = J_b_ * JtJ.inverse();
  // Kernel of the 3 x 4 matrix A = J_b^T: generalised cross product of its rows,
  // n_i = (-1)^i det(A without column i).
  const Eigen::Matrix<double, 3, 4> A = J_b_.transpose();
  for (int i = 0; i < 4; ++i) {
    Eigen::Matrix3d minor;
    for (int c = 0, k = 0; c < 4; ++c)
      if (c != i) minor.col(k++) = A.col(c);
    n_(i) = (i % 2 == 0 ? 1.0 : -1.0) * minor.determinant();
  }
  n_.normalize();
  for (int i = 0; i < 4; ++i) {
    if (std::abs(n_(i)) < 1e-9) continue;
    if (n_(i) < 0) n_ = -n_;
    break;
  }
  for (int i = 0; i < 4; ++i) radius_m_(i) = wheels[static_cast<size_t>(i)].radius_m;
}

Eigen::Vector4d TorqueAllocator::leastNorm(const Eigen::Vector3d& f_world, double phi_rad) const {
  const double c = std::cos(phi_rad), s = std::sin(phi_rad);
  const Eigen::Vector3d f_body(c * f_world.x() + s * f_world.y(),
                               -s * f_world.x() + c * f_world.y(), f_world.z());
  return J_pinvT_b_ * f_body;  // Eq. (7), first term
}

double TorqueAllocator::paperAlpha(const Eigen::Vector4d& tau0, const Eigen::Vector4d& normal_N,
                                   double alpha_limit_Nm, bool* at_limit) const {
  checkLoads(normal_N, "normal load");
  if (!std::isfinite(alpha_limit_Nm) || !(alpha_limit_Nm > 0))
    throw std::invalid_argument(fmt::format(
        "paper allocation: alpha limit must be finite and > 0, got {}", alpha_limit_Nm));
  if (at_limit) *at_limit = false;
  const double c2 = tau0.squaredNorm();
  if (c2 == 0) return 0.0;  // no force demanded: no torque
  const Eigen::Vector4d w = normal_N / normal_N.sum();
  const double a = w.dot(tau0), b = w.dot(n_);
  // H^2(alpha) = (a + b alpha)^2 / (c2 + alpha^2); maximised at alpha* = b c2 / a or, when
  // alpha* lies outside the bound (or a = 0), at the better end of [-limit, limit].
  auto H2 = [&](double alpha) { return (a + b * alpha) * (a + b * alpha) / (c2 + alpha * alpha); };
  // b = 0 (up to rounding): H^2 = a^2 / (c2 + alpha^2) peaks at alpha = 0.
  if (std::abs(b) <= 1e-12) return 0.0;
  if (std::abs(a) > 1e-12 * std::sqrt(c2)) {
    const double alpha_star = b * c2 / a;
    if (std::abs(alpha_star) <= alpha_limit_Nm) return alpha_star;
  }
  if (at_limit) *at_limit = true;
  const double up = H2(alpha_limit_Nm), down = H2(-alpha_limit_Nm);
  if (up != down) return up > down ? alpha_limit_Nm : -alpha_limit_Nm;
  return b >= 0 ? alpha_limit_Nm : -alpha_limit_Nm;  // a = 0: the end where H > 0
}

double TorqueAllocator::minMaxAlpha(const Eigen::Vector4d& tau0,
                                    const Eigen::Vector4d& capacity_Nm) const {
  checkLoads(capacity_Nm, "friction capacity");
  // A wheel without capacity must carry no torque: that fixes alpha (Eq. (11), tau_i = 0).
  for (int i = 0; i < 4; ++i) {
    if (capacity_Nm(i) > 0) continue;
    if (std::abs(n_(i)) < 1e-12)
      throw std::invalid_argument(fmt::format(
          "minmax allocation: wheel {} has no load and the null space cannot unload it", i + 1));
    return -tau0(i) / n_(i);
  }
  // F(alpha) = max_i |p_i + q_i alpha|: convex piecewise linear; its minimum lies where a line
  // crosses zero or where two of the lines +-(p_i + q_i alpha) meet.
  const Eigen::Vector4d p = tau0.cwiseQuotient(capacity_Nm), q = n_.cwiseQuotient(capacity_Nm);
  double best_alpha = 0.0, best = maxAbs(p, q, 0.0);
  auto consider = [&](double alpha) {
    const double F = maxAbs(p, q, alpha);
    if (F < best || (F == best && std::abs(alpha) < std::abs(best_alpha))) {
      best = F;
      best_alpha = alpha;
    }
  };
  for (int i = 0; i < 4; ++i) {
    if (q(i) != 0) consider(-p(i) / q(i));
    for (int j = i + 1; j < 4; ++j) {
      if (q(i) != q(j)) consider((p(j) - p(i)) / (q(i) - q(j)));    // equal
      if (q(i) != -q(j)) consider(-(p(j) + p(i)) / (q(i) + q(j)));  // opposite
    }
  }
  return best_alpha;
}

Eigen::Vector4d TorqueAllocator::frictionCapacity(const Eigen::Vector4d& normal_N,
                                                  double mu) const {
  if (!std::isfinite(mu) || !(mu > 0))
    throw std::invalid_argument(fmt::format("torque allocation: mu must be > 0, got {}", mu));
  checkLoads(normal_N, "normal load");
  return mu * radius_m_.cwiseProduct(normal_N);
}

AllocationResult TorqueAllocator::allocate(Allocation allocation, const Eigen::Vector3d& f_world,
                                           double phi_rad, const Eigen::Vector4d& normal_N,
                                           double mu, double alpha_limit_Nm) const {
  if (!f_world.allFinite() || !std::isfinite(phi_rad))
    throw std::invalid_argument("torque allocation: force or heading not finite");
  return distribute(allocation, leastNorm(f_world, phi_rad), normal_N, mu, alpha_limit_Nm);
}

AllocationResult TorqueAllocator::distribute(Allocation allocation, const Eigen::Vector4d& tau0,
                                             const Eigen::Vector4d& normal_N, double mu,
                                             double alpha_limit_Nm) const {
  if (!tau0.allFinite()) throw std::invalid_argument("torque allocation: least-norm torques not finite");
  AllocationResult out;
  switch (allocation) {
    case Allocation::kLeastNorm:
      break;
    case Allocation::kPaper:
      out.alpha_Nm = paperAlpha(tau0, normal_N, alpha_limit_Nm, &out.alpha_at_limit);
      break;
    case Allocation::kMinMax:
      out.alpha_Nm = minMaxAlpha(tau0, frictionCapacity(normal_N, mu));
      break;
  }
  out.tau_Nm = tau0 + out.alpha_Nm * n_;  // Eq. (11) / (13)
  return out;
}

bool TorqueAllocator::admissibleAlpha(const Eigen::Vector4d& tau0, const Eigen::Vector4d& capacity_Nm,
                                      double u, double* lo, double* hi) const {
  double a = -std::numeric_limits<double>::infinity(), b = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    const double bound = u * capacity_Nm(i);
    if (n_(i) == 0) {
      if (std::abs(tau0(i)) > bound) return false;
      continue;
    }
    double e0 = (-bound - tau0(i)) / n_(i), e1 = (bound - tau0(i)) / n_(i);
    if (e0 > e1) std::swap(e0, e1);
    a = std::max(a, e0);
    b = std::min(b, e1);
  }
  if (a > b) return false;
  *lo = a;
  *hi = b;
  return true;
}

}  // namespace omniloc::controller
