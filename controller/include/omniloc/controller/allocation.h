#pragma once
// Torque allocation for four wheels, Eq. (5)-(13).
//
// Eq. (5): f = J^T tau, with J (4 x 3) the wheel-angle Jacobian for world increments
// (x, y, phi), tau the wheel torques [N m] at the wheel axles and f = (fx [N], fy [N],
// mz [N m]) the generalised force in the world frame. With J = J_b R(phi)^T (J_b =
// data::wheelJacobian of the layout), J^{+T} f = J_b (J_b^T J_b)^-1 R(phi)^T f.
// Eq. (7), (10), (11): tau = J^{+T} f_d + alpha n, n the unit vector spanning the kernel of J^T
// (independent of phi; sign: its first non-zero component is positive). tau0 = J^{+T} f_d
// is orthogonal to n, so |tau|^2 = |tau0|^2 + alpha^2.
//
// Three choices of alpha [N m]:
// - least-norm: alpha = 0.
// - paper, Eq. (12)-(13): H(alpha) = w . tau / |tau|, w_i = N_i / m, m = sum N_i (Eq. (8)),
//   N_i the wheel normal loads. With a = w . tau0, b = w . n, c2 = |tau0|^2,
//   dH^2/dalpha = 0 is the quadratic  a b alpha^2 + (a^2 - b^2 c2) alpha - a b c2 = 0
//   = -(a + b alpha)(a alpha - b c2), roots -a/b (H = 0) and alpha* = b c2 / a (max of H^2;
//   the max of H itself when a > 0; for a < 0, H has no maximiser, so |H| is maximised).
//   When a -> 0 the criterion asks for unbounded internal torques: alpha is restricted to
//   |alpha| <= alpha_limit_Nm and the result says when the bound is active (for a = 0 exactly,
//   at the end where H > 0). Example: the paper's layout driving along x = y with the centre
//   of mass centred and one wheel on a bump has a = 0. b = 0 (equal
//   diagonal load sums N1 + N3 = N2 + N4 in the paper's layout) gives alpha* = 0.
// - minmax: minimise max_i |tau_i| / C_i, C_i = r_i mu_i N_i the friction capacity [N m];
//   convex piecewise linear in alpha, solved exactly over its breakpoints. A lifted wheel
//   (N_i = 0, at most one) must carry no torque, which fixes alpha = -tau0_i / n_i.
// Loads and capacities must be finite and >= 0 with at most one zero, else
// std::invalid_argument.

#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <string_view>
#include <vector>

namespace omniloc::controller {

enum class Allocation { kLeastNorm, kPaper, kMinMax };
// "least-norm", "paper", "minmax"; throws std::invalid_argument for other names.
Allocation parseAllocation(std::string_view name);
std::string_view allocationName(Allocation allocation);

struct AllocationResult {
  Eigen::Vector4d tau_Nm = Eigen::Vector4d::Zero();  // wheel torques
  double alpha_Nm = 0.0;                             // null-space amount, Eq. (11)
  bool alpha_at_limit = false;                       // paper: |alpha| bound active
};

// Eq. (12): H = (N / sum N) . tau / |tau|; 0 for tau = 0.
double paperCriterion(const Eigen::Vector4d& tau_Nm, const Eigen::Vector4d& normal_N);
// max_i |tau_i| / capacity_i (a wheel with tau_i = 0 counts 0, also at zero capacity).
double peakUtilisation(const Eigen::Vector4d& tau_Nm, const Eigen::Vector4d& capacity_Nm);

class TorqueAllocator {
 public:
  // Exactly four wheels of rank 3; throws std::invalid_argument otherwise.
  explicit TorqueAllocator(const std::vector<data::WheelGeometry>& wheels);

  const Eigen::Matrix<double, 4, 3>& J_wheels_twist() const { return J_b_; }
  const Eigen::Vector4d& nullVector() const { return n_; }
  Eigen::Vector4d wheelRadii_m() const { return radius_m_; }

  // Eq. (7) first term: tau0 = J^{+T} f_d for the world force f_world at heading phi_rad.
  Eigen::Vector4d leastNorm(const Eigen::Vector3d& f_world, double phi_rad) const;
  // Eq. (12)-(13) closed form; alpha_limit_Nm > 0.
  double paperAlpha(const Eigen::Vector4d& tau0_Nm, const Eigen::Vector4d& normal_N,
                    double alpha_limit_Nm, bool* at_limit = nullptr) const;
  // Exact min-max friction utilisation.
  double minMaxAlpha(const Eigen::Vector4d& tau0_Nm, const Eigen::Vector4d& capacity_Nm) const;
  // Friction capacity r_i mu N_i; throws std::invalid_argument unless mu > 0 (and loads as above).
  Eigen::Vector4d frictionCapacity(const Eigen::Vector4d& normal_N, double mu) const;

  // Eq. (11) with the chosen alpha. normal_N: wheel loads [N] (paper, minmax); mu: friction
  // coefficient (minmax); alpha_limit_Nm: bound for the paper's alpha. Throws
  // std::invalid_argument for non-finite forces or invalid loads / parameters.
  AllocationResult allocate(Allocation allocation, const Eigen::Vector3d& f_world, double phi_rad,
                            const Eigen::Vector4d& normal_N, double mu,
                            double alpha_limit_Nm) const;
  // The same for a given least-norm part tau0 = J^{+T} f_d (finite).
  AllocationResult distribute(Allocation allocation, const Eigen::Vector4d& tau0_Nm,
                              const Eigen::Vector4d& normal_N, double mu,
                              double alpha_limit_Nm) const;
  // The interval [lo, hi] of alpha with |tau0_i + alpha n_i| <= u C_i on every wheel; false
  // (lo, hi untouched) when it is empty. u >= 0.
  bool admissibleAlpha(const Eigen::Vector4d& tau0_Nm, const Eigen::Vector4d& capacity_Nm,
                       double u, double* lo, double* hi) const;

 private:
  Eigen::Matrix<double, 4, 3> J_b_;
  Eigen::Matrix<double, 4, 3> J_pinvT_b_;  // J_b (J_b^T J_b)^-1
  Eigen::Vector4d n_;
  Eigen::Vector4d radius_m_;
};

}  // namespace omniloc::controller
