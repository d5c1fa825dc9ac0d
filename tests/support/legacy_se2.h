#pragma once
// The SE(2) formulas that omniloc/core/se2.h replaced, their arithmetic as on main before it:
// the reference of the tests that show old and new agree.

#include <omniloc/core/se2.h>

#include <cmath>

#include <Eigen/Core>
#include <mrpt/math/wrap2pi.h>

namespace omniloc::test::legacy {

// odometry/src/integrator.cpp composeArc and fusion/src/segment_cost.h composeArc: the same
// V(a) (series below |a| = 1e-4), composed as x + c dx - s dy and as x += c dx - s dy.
inline void vTerms1e4(double a, double& s_over_a, double& one_minus_c_over_a) {
  if (std::abs(a) < 1e-4) {
    const double a2 = a * a;
    s_over_a = 1.0 - a2 / 6.0 + a2 * a2 / 120.0;
    one_minus_c_over_a = a / 2.0 - a * a2 / 24.0;
  } else {
    s_over_a = std::sin(a) / a;
    one_minus_c_over_a = (1.0 - std::cos(a)) / a;
  }
}
inline void composeArcOdometry(double x, double y, double phi, const Eigen::Vector3d& xi, double out[3]) {
  double s_over_a, one_minus_c_over_a;
  vTerms1e4(xi.z(), s_over_a, one_minus_c_over_a);
  const double dx = s_over_a * xi.x() - one_minus_c_over_a * xi.y();
  const double dy = one_minus_c_over_a * xi.x() + s_over_a * xi.y();
  const double c = std::cos(phi), s = std::sin(phi);
  out[0] = x + c * dx - s * dy, out[1] = y + s * dx + c * dy, out[2] = phi + xi.z();
}
inline void composeArcSegmentCost(double& x, double& y, double& phi, const Eigen::Vector3d& xi) {
  double s_over_a, one_minus_c_over_a;
  vTerms1e4(xi.z(), s_over_a, one_minus_c_over_a);
  const double dx = s_over_a * xi.x() - one_minus_c_over_a * xi.y(), dy = one_minus_c_over_a * xi.x() + s_over_a * xi.y();
  const double c = std::cos(phi), s = std::sin(phi);
  x += c * dx - s * dy;
  y += s * dx + c * dy;
  phi += xi.z();
}

inline void composeArcJacobians(double phi, const Eigen::Vector3d& xi, Eigen::Matrix3d& J_out_pose, Eigen::Matrix3d& J_out_xi) {
  const double a = xi.z(), u = xi.x(), v = xi.y();
  double S, C, dS, dC;
  if (std::abs(a) < 1e-2) {
    const double a2 = a * a;
    S = 1.0 - a2 / 6.0 * (1.0 - a2 / 20.0 * (1.0 - a2 / 42.0));
    C = a / 2.0 * (1.0 - a2 / 12.0 * (1.0 - a2 / 30.0 * (1.0 - a2 / 56.0)));
    dS = -a / 3.0 * (1.0 - a2 / 10.0 * (1.0 - a2 / 28.0));
    dC = 0.5 * (1.0 - a2 / 4.0 * (1.0 - a2 / 18.0 * (1.0 - a2 / 40.0)));
  } else {
    const double sa = std::sin(a), ca = std::cos(a);
    S = sa / a;
    C = (1.0 - ca) / a;
    dS = (a * ca - sa) / (a * a);
    dC = (a * sa - (1.0 - ca)) / (a * a);
  }
  const double bx = S * u - C * v, by = C * u + S * v;
  const double c = std::cos(phi), s = std::sin(phi);
  J_out_pose << 1, 0, -(s * bx + c * by), 0, 1, c * bx - s * by, 0, 0, 1;
  const double bxa = dS * u - dC * v, bya = dC * u + dS * v;
  J_out_xi << c * S - s * C, -c * C - s * S, c * bxa - s * bya, s * S + c * C, -s * C + c * S, s * bxa + c * bya, 0, 0, 1;
}

// sim/src/plant.cpp: one physics step of length dt at body velocity v, rate omega.
inline Eigen::Vector3d plantStep(const Eigen::Vector3d& T, const Eigen::Vector2d& v, double omega, double dt) {
  const double a = omega * dt;
  const double A = std::abs(a) < 1e-9 ? 1.0 - a * a / 6 : std::sin(a) / a;
  const double B = std::abs(a) < 1e-9 ? a / 2 : (1.0 - std::cos(a)) / a;
  const Eigen::Vector2d step(dt * (A * v.x() - B * v.y()), dt * (B * v.x() + A * v.y()));
  const double c = std::cos(T.z()), s = std::sin(T.z());
  return {T.x() + (c * step.x() - s * step.y()), T.y() + (s * step.x() + c * step.y()), T.z() + a};
}

// odometry::logRelative (mrpt wrap, threshold 1e-6) and fusion's copy (remainder, division).
inline Eigen::Vector3d logRelativeOdometry(const se2::Pose<double>& a, const se2::Pose<double>& b) {
  const double c = std::cos(a.phi), s = std::sin(a.phi);
  const double dx = c * (b.x - a.x) + s * (b.y - a.y), dy = -s * (b.x - a.x) + c * (b.y - a.y);
  const double th = mrpt::math::wrapToPi(b.phi - a.phi);
  double sa = 1, ca = 0.5 * th;
  if (std::abs(th) > 1e-6) sa = std::sin(th) / th, ca = (1 - std::cos(th)) / th;
  const double k = 1.0 / (sa * sa + ca * ca);
  return {k * (sa * dx + ca * dy), k * (-ca * dx + sa * dy), th};
}
inline Eigen::Vector3d logRelativeFusion(const se2::Pose<double>& a, const se2::Pose<double>& b) {
  const double c = std::cos(a.phi), s = std::sin(a.phi);
  const double dxw = b.x - a.x, dyw = b.y - a.y;
  const double rx = c * dxw + s * dyw, ry = -s * dxw + c * dyw;
  const double phi = std::remainder(b.phi - a.phi, 2.0 * M_PI);
  double s_a = 1.0, c_a = 0.5 * phi;
  if (std::abs(phi) > 1e-6) {
    s_a = std::sin(phi) / phi;
    c_a = (1.0 - std::cos(phi)) / phi;
  }
  const double det = s_a * s_a + c_a * c_a;
  return {(s_a * rx + c_a * ry) / det, (-c_a * rx + s_a * ry) / det, phi};
}


}  // namespace omniloc::test::legacy
