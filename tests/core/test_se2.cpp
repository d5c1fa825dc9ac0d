// omniloc/core/se2.h: group properties (exp(log(T)) = T, T T^-1 = I, the adjoint), Jacobians
// against central differences, the V(a) series against a long-double reference, double and
// ceres::Jet agreeing, and the formulas it replaced (support/legacy_se2.h) agreeing with it.

#include <omniloc/core/se2.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <mrpt/math/wrap2pi.h>

#include "support/legacy_se2.h"
#include "support/numeric_jacobian.h"

namespace omniloc::se2 {
namespace {

using P = Pose<double>;
constexpr double kPi = std::numbers::pi;
constexpr double kEps = 0x1p-53;  // unit roundoff

Eigen::Vector3d vec(const P& p) { return {p.x, p.y, p.phi}; }
P pose(const Eigen::Vector3d& v) { return {v(0), v(1), v(2)}; }

// Angles around every threshold that the replaced copies used (1e-9, 1e-6, 1e-4, 1e-2) and
// around this one (a^2 = 1e-2), tiny, large and random ones, both signs.
std::vector<double> angles() {
  std::vector<double> a = {0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-5, 1e-3, 0.05, 0.3, 1.0, 2.0, 3.0, kPi - 1e-9};
  for (double t : {1e-9, 1e-6, 1e-4, 1e-2, std::sqrt(kSeriesMaxA2)})
    for (double f : {1 - 1e-12, 1.0, 1 + 1e-12, 0.5, 2.0}) a.push_back(t * f);
  std::mt19937 rng(41);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (int i = 0; i < 50; ++i) a.push_back(u(rng));
  for (size_t i = 0, n = a.size(); i < n; ++i) a.push_back(-a[i]);
  return a;
}

// S(a), C(a) and their derivatives in long double: summed series for |a| <= 1 (no
// cancellation), closed forms beyond.
void referenceTerms(double a_d, long double& S, long double& C, long double& dS, long double& dC) {
  const long double a = a_d;
  if (a == 0) {
    S = 1, C = 0, dS = 0, dC = 0.5L;
    return;
  }
  if (std::abs(a) > 1) {
    const long double s = std::sin(a), h = std::sin(a / 2);
    S = s / a;
    C = 2 * h * h / a;
    dS = (a * std::cos(a) - s) / (a * a);
    dC = (a * s - 2 * h * h) / (a * a);
    return;
  }
  // S = sum (-1)^k a^2k / (2k+1)!, C = sum (-1)^k a^(2k+1) / (2k+2)!, term by term derivatives.
  S = C = dS = dC = 0;
  long double p = 1;  // a^n / n!, n = 0, 1, 2, ...
  for (int n = 0; n < 40; ++n) {
    if (n > 0) p *= a / n;
    const int k = n / 2;
    const long double sign = k % 2 == 0 ? 1 : -1;
    if (n % 2 == 0) {
      // a^n / (n+1)! = p / (n+1) contributes to S; derivative n a^(n-1) / (n+1)!.
      S += sign * p / (n + 1);
      if (n > 0) dS += sign * n * (p / a) / (n + 1);
    } else {
      // a^n / (n+1)! contributes to C with the sign of k.
      C += sign * p / (n + 1);
      dC += sign * n * (n == 1 ? 1.0L / 2 : (p / a) / (n + 1));
    }
  }
}

TEST(Se2, VTermsExactToRoundingAroundTheSeriesThreshold) {
  // The series (a^2 < 1e-2) within a few ulp of the exact values; the closed form within its
  // bound eps / (a^2 / 2) (the 1 - cos(a) cancellation), which the series avoids below.
  for (double a : angles()) {
    if (std::abs(a) >= kPi) continue;
    long double S, C, dS, dC;
    referenceTerms(a, S, C, dS, dC);
    double s, c, ds, dc;
    vTerms(a, s, c, ds, dc);
    const bool series = a * a < kSeriesMaxA2;
    const double tol_c = series ? 4 * kEps : 4 * kEps + 2 * kEps / (a * a);
    const double tol_d = series ? 0.0 : 16 * kEps * (1 + 1 / (a * a));  // closed form: absolute
    EXPECT_LE(std::abs(s - S), 4 * kEps * std::abs(S)) << "a=" << a;
    EXPECT_LE(std::abs(c - C), tol_c * std::abs(C)) << "a=" << a;
    EXPECT_LE(std::abs(ds - dS), 4 * kEps * std::abs(dS) + tol_d) << "a=" << a;
    EXPECT_LE(std::abs(dc - dC), 4 * kEps * std::abs(dC) + tol_d) << "a=" << a;
    double s1, c1;
    vTerms(a, s1, c1);
    EXPECT_EQ(s1, s);
    EXPECT_EQ(c1, c);
  }
  // Both sides of the switch agree to rounding: the series is not a different function.
  const double at = std::sqrt(kSeriesMaxA2);
  double s_series, c_series, s_closed, c_closed;
  vSeries(at, s_series, c_series);
  vClosedForm(at, s_closed, c_closed);
  EXPECT_NEAR(s_series, s_closed, 2 * kEps);
  EXPECT_NEAR(c_series, c_closed, 2 * kEps / (at * at) * c_closed);
}

TEST(Se2, ExpOfLogIsTheIdentityMap) {
  std::mt19937 rng(43);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (double a : angles()) {
    const P T{u(rng), u(rng), a};
    const P back = exp(log(T));
    EXPECT_NEAR(back.x, T.x, 4e-15 * (1 + std::abs(T.x))) << "phi=" << a;
    EXPECT_NEAR(back.y, T.y, 4e-15 * (1 + std::abs(T.y))) << "phi=" << a;
    EXPECT_EQ(back.phi, T.phi);
    // log(exp(xi)) = xi for |a| < pi.
    const Eigen::Vector3d xi(u(rng), u(rng), a);
    EXPECT_LT((log(exp(xi)) - xi).cwiseAbs().maxCoeff(), 1e-14) << "a=" << a;
  }
  EXPECT_EQ(vec(exp(Eigen::Vector3d::Zero().eval())), Eigen::Vector3d::Zero());
  EXPECT_EQ(log(identity<double>()), Eigen::Vector3d::Zero());
  // The heading is wrapped: a pose 2 pi further round has the same log.
  const P T{0.3, -0.2, 0.4};
  EXPECT_LT((log(P{T.x, T.y, T.phi + 2 * kPi}) - log(T)).norm(), 1e-15);
}

TEST(Se2, ComposeInverseBetweenAndAdjoint) {
  std::mt19937 rng(47);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const P A{u(rng), u(rng), 3 * u(rng)}, B{u(rng), u(rng), 3 * u(rng)}, C{u(rng), u(rng), 3 * u(rng)};
    EXPECT_LT(vec(compose(A, inverse(A))).norm(), 1e-15);
    EXPECT_LT(vec(compose(inverse(A), A)).norm(), 1e-15);
    EXPECT_LT((vec(compose(compose(A, B), C)) - vec(compose(A, compose(B, C)))).norm(), 1e-14);
    EXPECT_LT((vec(between(A, B)) - vec(compose(inverse(A), B))).norm(), 1e-14);
    EXPECT_LT((vec(compose(A, between(A, B))) - vec(B)).norm(), 1e-14);
    // T exp(xi) T^-1 = exp(Ad(T) xi).
    const Eigen::Vector3d xi(u(rng), u(rng), 2 * u(rng));
    const P lhs = compose(compose(A, exp(xi)), inverse(A)), rhs = exp(Eigen::Vector3d(adjoint(A) * xi));
    EXPECT_LT((vec(lhs) - vec(rhs)).norm(), 1e-14) << "trial " << trial;
  }
  EXPECT_EQ(vec(compose(identity<double>(), P{1, 2, 3})), Eigen::Vector3d(1, 2, 3));
}

TEST(Se2, ComposeExpJacobiansMatchCentralDifferences) {
  std::mt19937 rng(53);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double a : angles()) {
    const P T{u(rng), u(rng), 3 * u(rng)};
    const Eigen::Vector3d xi(u(rng), u(rng), a);
    Eigen::Matrix3d J_pose, J_xi;
    composeExpJacobians(T, xi, J_pose, J_xi);
    const double h = 1e-5;
    const Eigen::MatrixXd J_pose_num =
        test::numericJacobian([&](const Eigen::Vector3d& p) { return vec(compose(pose(p), exp(xi))); }, vec(T), h);
    const Eigen::MatrixXd J_xi_num =
        test::numericJacobian([&](const Eigen::Vector3d& x) { return vec(compose(T, exp(x))); }, xi, h);
    EXPECT_LT((J_pose - J_pose_num).cwiseAbs().maxCoeff(), 1e-8) << "a=" << a;
    EXPECT_LT((J_xi - J_xi_num).cwiseAbs().maxCoeff(), 1e-8) << "a=" << a;
  }
}

TEST(Se2, DoubleAndJetAgree) {
  using J3 = ceres::Jet<double, 3>;
  std::mt19937 rng(59);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double a : angles()) {
    const P T{u(rng), u(rng), 3 * u(rng)};
    const Eigen::Vector3d xi(u(rng), u(rng), a);
    const Vector3<J3> xi_j(J3(xi(0), 0), J3(xi(1), 1), J3(xi(2), 2));
    const Pose<J3> T_j{J3(T.x), J3(T.y), J3(T.phi)};
    const Pose<J3> out_j = compose(T_j, exp(xi_j));
    const P out = compose(T, exp(xi));
    // Same values (to the bit on the series branch; Jet division multiplies by the inverse),
    // derivatives equal to the analytic Jacobian.
    const double tol = a * a < kSeriesMaxA2 ? 0.0 : 4 * kEps * 4;
    EXPECT_NEAR(out_j.x.a, out.x, tol);
    EXPECT_NEAR(out_j.y.a, out.y, tol);
    EXPECT_EQ(out_j.phi.a, out.phi);
    Eigen::Matrix3d J_pose, J_xi, J_jet;
    composeExpJacobians(T, xi, J_pose, J_xi);
    J_jet << out_j.x.v.transpose(), out_j.y.v.transpose(), out_j.phi.v.transpose();
    EXPECT_LT((J_jet - J_xi).cwiseAbs().maxCoeff(), 1e-12) << "a=" << a;
    // The Jet Jacobians of the Jacobian function itself carry the same values.
    Matrix3<J3> Jp_j, Jx_j;
    composeExpJacobians(T_j, xi_j, Jp_j, Jx_j);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(Jp_j(r, c).a, J_pose(r, c), tol);
        EXPECT_NEAR(Jx_j(r, c).a, J_xi(r, c), tol);
      }
    // log: same values; d log(exp(xi)) / d xi = I for |a| < pi.
    const Vector3<J3> back = log(exp(xi_j));
    const Eigen::Vector3d back_d = log(exp(xi));
    for (int r = 0; r < 3; ++r) {
      EXPECT_NEAR(back(r).a, back_d(r), 4 * kEps * 4);  // log divides by det on both branches
      EXPECT_LT((back(r).v - Eigen::Vector3d::Unit(r)).cwiseAbs().maxCoeff(), 1e-12) << "a=" << a;
    }
    const Pose<J3> inv_j = inverse(T_j), rel_j = between(T_j, out_j);
    EXPECT_EQ(inv_j.x.a, inverse(T).x);
    EXPECT_NEAR(rel_j.y.a, between(T, out).y, tol);
    EXPECT_EQ(adjoint(T_j)(0, 2).a, adjoint(T)(0, 2));
  }
}

TEST(Se2, WrapToPiIsExactInsideTheRange) {
  for (double a : angles()) EXPECT_EQ(wrapToPi(a), a);  // |a| < pi
  EXPECT_NEAR(wrapToPi(3 * kPi + 0.25), -kPi + 0.25, 1e-15);
  EXPECT_NEAR(wrapToPi(-7.0), -7.0 + 2 * kPi, 1e-15);
  EXPECT_LE(std::abs(wrapToPi(1e6)), kPi);
  const ceres::Jet<double, 1> w = wrapToPi(ceres::Jet<double, 1>(5.0, 0));
  EXPECT_EQ(w.a, wrapToPi(5.0));
  EXPECT_EQ(w.v(0), 1.0);
}


// Old and new agree per step within 1e-12 (m, rad) plus, where an old copy used its closed
// form below a = 0.1, that form's own rounding: eps / |a| in C (1 - cos(a) cancels) times
// |(u, v)|, 1.1e-13 for a 1 mm step at |a| = 1e-6. The new value is within 4 eps |(u, v)| of the
// exact one (long-double reference) at every angle.
TEST(Se2Legacy, ReplacedFormulasAgreeWithin1e12) {
  std::mt19937 rng(61);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const double scale_m : {1e-3, 0.1, 1.0})
    for (double a : angles()) {
      if (std::abs(a) >= kPi) continue;
      const P T{u(rng), u(rng), 3 * u(rng)};
      const Eigen::Vector3d xi(scale_m * u(rng), scale_m * u(rng), a);
      // Bound of the old closed form's cancellation, where it was used, and a long-double exp.
      long double S, C, dS, dC;
      referenceTerms(a, S, C, dS, dC);
      const double v_m = xi.head<2>().norm();
      auto cancellation = [&](double threshold, double angle) {
        return std::abs(angle) >= threshold && angle != 0 ? kEps / std::abs(angle) * v_m : 0.0;
      };
      const double tol = 1e-12;
      SCOPED_TRACE(testing::Message() << "a=" << a << " scale=" << scale_m);
      const P now = compose(T, exp(xi));
      // odometry composeArc (1e-4) and segment_cost (1e-4, compose by +=).
      double old[3];
      test::legacy::composeArcOdometry(T.x, T.y, T.phi, xi, old);
      EXPECT_LE((vec(now) - Eigen::Vector3d(old[0], old[1], old[2])).cwiseAbs().maxCoeff(), tol + cancellation(1e-4, a));
      double x = T.x, y = T.y, phi = T.phi;
      test::legacy::composeArcSegmentCost(x, y, phi, xi);
      EXPECT_LE((vec(now) - Eigen::Vector3d(x, y, phi)).cwiseAbs().maxCoeff(), tol + cancellation(1e-4, a));
      // composeArcJacobians (series below 1e-2): its closed-form derivatives cancel as eps / a^2.
      Eigen::Matrix3d Jp, Jx, Jp_old, Jx_old;
      composeExpJacobians(T, xi, Jp, Jx);
      test::legacy::composeArcJacobians(T.phi, xi, Jp_old, Jx_old);
      const double jac_cancel = std::abs(a) >= 1e-2 && std::abs(a) < 0.1 ? 4 * kEps / (a * a) * v_m : 0.0;
      EXPECT_LE((Jp - Jp_old).cwiseAbs().maxCoeff(), tol + cancellation(1e-2, a));
      EXPECT_LE((Jx - Jx_old).cwiseAbs().maxCoeff(), tol + cancellation(1e-2, a) + jac_cancel);
      // log of the relative pose (1e-6), both copies.
      const P b = compose(T, exp(xi));
      const double th = b.phi - T.phi;  // the heading change the old copies saw (rounded)
      const Eigen::Vector3d log_now = log(between(T, b));
      EXPECT_LE((log_now - test::legacy::logRelativeOdometry(T, b)).cwiseAbs().maxCoeff(),
                tol + cancellation(1e-6, mrpt::math::wrapToPi(th)) + 4 * kEps);  // mrpt's wrap: to ulp(pi)
      EXPECT_LE((log_now - test::legacy::logRelativeFusion(T, b)).cwiseAbs().maxCoeff(), tol + cancellation(1e-6, th));
      // The plant (1e-9): a 1 ms step at up to scale_m * 1000 m/s.
      const double dt = 1e-3, omega = a / dt;
      const Eigen::Vector2d v = xi.head<2>() / dt;
      const Eigen::Vector3d plant_old = test::legacy::plantStep(vec(T), v, omega, dt);
      const P plant_now = compose(T, exp(Eigen::Vector3d(dt * v.x(), dt * v.y(), omega * dt)));
      EXPECT_LE((vec(plant_now) - plant_old).cwiseAbs().maxCoeff(), tol + cancellation(1e-9, a));
      // The new exp is the exact one to rounding (the closed form, beyond the series, to its
      // cancellation: eps / |a| <= 10 eps).
      const long double ex = S * xi(0) - C * xi(1), ey = C * xi(0) + S * xi(1);
      const P step = exp(xi);
      const double exact_tol = (4 * kEps + (a * a < kSeriesMaxA2 ? 0.0 : kEps / std::abs(a))) * v_m;
      EXPECT_LE(std::abs(step.x - static_cast<double>(ex)), exact_tol + 1e-300);
      EXPECT_LE(std::abs(step.y - static_cast<double>(ey)), exact_tol + 1e-300);
    }
}

}  // namespace
}  // namespace omniloc::se2
