#pragma once
// Dead reckoning on SE(2): each body increment xi = (dx, dy, dphi) is treated as a constant
// body twist over the sample, so T_world_body(k) = T_world_body(k-1) * exp(xi) (exact arc;
// exp, log and V(a) of omniloc/core/se2.h).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/core/se2.h>

#include <cmath>

#include <Eigen/Core>
#include <mrpt/math/TPose2D.h>

namespace omniloc::odometry {

// T_world_body * exp(xi_body).
mrpt::math::TPose2D composeArc(const mrpt::math::TPose2D& T_world_body, const Eigen::Vector3d& xi_body);

// The body increment xi with composeArc(a, xi) = b (exact SE(2) log of a^-1 b; heading
// difference wrapped to [-pi, pi]).
Eigen::Vector3d logRelative(const mrpt::math::TPose2D& a, const mrpt::math::TPose2D& b);

// First-order Jacobians of composeArc at (T_world_body, xi_body):
// J_out_pose = d(out)/d(x, y, phi), J_out_xi = d(out)/d(dx, dy, dphi).
void composeArcJacobians(const mrpt::math::TPose2D& T_world_body, const Eigen::Vector3d& xi_body,
                         Eigen::Matrix3d& J_out_pose, Eigen::Matrix3d& J_out_xi);

// Conversions to the scalar-templated core (omniloc/core/se2.h).
inline se2::Pose<double> toSe2(const mrpt::math::TPose2D& p) { return {p.x, p.y, p.phi}; }
inline mrpt::math::TPose2D toTPose(const se2::Pose<double>& p) { return {p.x, p.y, p.phi}; }

// composeArc without per-sample trigonometry: the heading's (cos, sin) is carried and rotated
// by each increment (se2::vTerms, renormalised every 16 steps), phi is summed unwrapped. Agrees with chained composeArc to rounding.
class ArcIntegrator {
 public:
  explicit ArcIntegrator(const mrpt::math::TPose2D& start);
  // One step = increment() (no state: batched by hot loops) + apply() (the state update).
  struct Increment {
    double bx, by, a, ca, sa;  // V(a) [dx dy]^T, a = dphi, cos(a), sin(a)
  };
  [[gnu::always_inline]] static Increment fromTerms(double dx, double dy, double a, double s_a, double c_a) {
    return {s_a * dx - c_a * dy, c_a * dx + s_a * dy, a, 1.0 - a * c_a, a * s_a};
  }
  [[gnu::always_inline]] static Increment increment(double dx, double dy, double dphi) {
    double s_a, c_a;
    se2::vTerms(dphi, s_a, c_a);
    return fromTerms(dx, dy, dphi, s_a, c_a);
  }
  [[gnu::always_inline]] void apply(const Increment& v) {
    x_ += c_ * v.bx - s_ * v.by;
    y_ += s_ * v.bx + c_ * v.by;
    phi_ += v.a;
    const double c = c_ * v.ca - s_ * v.sa, s = s_ * v.ca + c_ * v.sa;
    if ((++steps_ & 15u) == 0) {  // renormalise: |(c, s)| drifts ~1e-16 per step
      const double k = 1.5 - 0.5 * (c * c + s * s);
      c_ = k * c;
      s_ = k * s;
    } else {
      c_ = c;
      s_ = s;
    }
  }
  [[gnu::always_inline]] void step(double dx, double dy, double dphi) { apply(increment(dx, dy, dphi)); }
  mrpt::math::TPose2D pose() const { return {x_, y_, phi_}; }

 private:
  double x_, y_, phi_, c_, s_;
  unsigned steps_ = 0;
};

// Least-squares dead reckoning of every encoder sample, starting at the identity at the
// first sample (t on the encoder clock).
data::Trajectory deadReckon(const data::Platform& platform, const data::EncoderLog& log);

// Re-anchors `odometry` so that it passes through `T_world_anchor` at time t_anchor_s:
// T'(t) = T_world_anchor * T(t_anchor)^-1 * T(t). Throws std::invalid_argument if t_anchor_s
// lies outside the odometry's time span.
data::Trajectory anchorAt(const data::Trajectory& odometry, double t_anchor_s,
                          const mrpt::math::TPose2D& T_world_anchor);

}  // namespace omniloc::odometry
