#include <omniloc/controller/position_control.h>
#include <omniloc/controller/rate_control.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

namespace omniloc::controller {
namespace {

data::Platform paperPlatform(double gear_ratio) {
  data::Platform p;
  p.wheel_radius_m = 0.1;
  p.half_base_m = 0.25;
  p.gear_ratio = gear_ratio;
  p.encoder_counts_per_rev = 2048;
  return p;
}

// Rolling angle of each wheel for a finite rigid displacement x -> x_d: the contact point's
// displacement along the wheel's rolling direction, / (r cos(gamma)), using the mean of the
// start and end rolling directions. Independent of wheelJacobian; differs from the linear
// Eq. (3) by O(|dx|^2).
Eigen::VectorXd rollingAngles(const std::vector<data::WheelGeometry>& wheels,
                              const Eigen::Vector3d& x, const Eigen::Vector3d& x_d) {
  auto rot = [](double phi) {
    Eigen::Matrix2d R;
    R << std::cos(phi), -std::sin(phi), std::sin(phi), std::cos(phi);
    return R;
  };
  Eigen::VectorXd theta(static_cast<Eigen::Index>(wheels.size()));
  for (size_t i = 0; i < wheels.size(); ++i) {
    const data::WheelGeometry& w = wheels[i];
    const Eigen::Vector2d p0 = x.head<2>() + rot(x.z()) * w.p_body_m;
    const Eigen::Vector2d p1 = x_d.head<2>() + rot(x_d.z()) * w.p_body_m;
    const double a = w.drive_angle_rad + w.roller_angle_rad;
    const Eigen::Vector2d a_body(std::cos(a), std::sin(a));
    const Eigen::Vector2d a_world = 0.5 * (rot(x.z()) + rot(x_d.z())) * a_body;
    theta(static_cast<Eigen::Index>(i)) =
        (p1 - p0).dot(a_world) / (w.radius_m * std::cos(w.roller_angle_rad));
  }
  return theta;
}

TEST(PositionControl, Eq3EqualsPaperJacobianTimesGear) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  const PositionController ctrl(paperPlatform(1.0), {1.0, 0.0, 0.0});
  const PositionController geared(paperPlatform(12.5), {1.0, 0.0, 0.0});
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d x(u(rng), u(rng), u(rng));
    const Eigen::Vector3d e(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    const Eigen::Vector4d expected = data::paperJacobianWorld(0.1, 0.25, x.z()) * e;
    EXPECT_LT((ctrl.motorAngleIncrements(x + e, x) - expected).norm(), 1e-12);
    EXPECT_LT((geared.motorAngleIncrements(x + e, x) - 12.5 * expected).norm(), 1e-11);
  }
}

// Eq. (3) against the wheels' rolling for a small rigid displacement, paper and mecanum layouts.
TEST(PositionControl, Eq3MatchesRollingOfSmallDisplacement) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  data::Platform mecanum = paperPlatform(3.0);
  const double q = std::numbers::pi / 4;
  mecanum.wheels = {{Eigen::Vector2d(0.2, 0.15), 0.0, -q, 0.05},
                    {Eigen::Vector2d(0.2, -0.15), 0.0, q, 0.05},
                    {Eigen::Vector2d(-0.2, 0.15), 0.0, q, 0.05},
                    {Eigen::Vector2d(-0.2, -0.15), 0.0, -q, 0.05}};
  for (const data::Platform& platform : {paperPlatform(2.0), mecanum}) {
    const PositionController ctrl(platform, {1.0, 0.0, 0.0});
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d x(u(rng), u(rng), 3.0 * u(rng));
      const Eigen::Vector3d dir(u(rng), u(rng), u(rng));
      auto error = [&](double scale) {
        const Eigen::Vector3d dx = scale * dir;
        const Eigen::VectorXd truth =
            platform.gear_ratio * rollingAngles(platform.layout(), x, x + dx);
        return (ctrl.motorAngleIncrements(x + dx, x) - truth).norm() / truth.norm();
      };
      // Relative error O(|dx|): small, and ten times smaller for a ten times smaller step.
      const double e3 = error(1e-3), e4 = error(1e-4);
      EXPECT_LT(e3, 1e-2) << "trial " << trial;
      EXPECT_LT(e4, 1e-3) << "trial " << trial;
      EXPECT_LT(e4, 0.2 * e3) << "trial " << trial;
    }
  }
}

TEST(PositionControl, HeadingErrorIsWrapped) {
  const double pi = std::numbers::pi;
  const Eigen::Vector3d e =
      poseError(Eigen::Vector3d(1.0, 2.0, pi - 0.01), Eigen::Vector3d(0.5, 2.5, -pi + 0.01));
  EXPECT_NEAR(e.x(), 0.5, 1e-15);
  EXPECT_NEAR(e.y(), -0.5, 1e-15);
  EXPECT_NEAR(e.z(), -0.02, 1e-12);
  EXPECT_NEAR(poseError(Eigen::Vector3d(0, 0, pi), Eigen::Vector3d(0, 0, 0)).z(), pi, 1e-15);
  EXPECT_NEAR(poseError(Eigen::Vector3d(0, 0, -pi), Eigen::Vector3d(0, 0, 0)).z(), pi, 1e-15);
}

// Eq. (3) + (4): each wheel's torque is the PID of its motor angle error and rate, limited.
TEST(PositionControl, UpdateAppliesEq4PerWheel) {
  const data::Platform platform = paperPlatform(2.0);
  const PidGains gains{3.0, 0.2, 5.0, 0.5};
  PositionController ctrl(platform, gains);
  const Eigen::Vector3d x(0.1, 0.2, 0.4), x_d(0.11, 0.19, 0.41);
  const Eigen::Vector3d xd(0.01, 0.0, 0.0), xd_d(0.05, 0.02, 0.1);
  const double dt = 0.001;
  const Eigen::Matrix<double, 4, 3> DJ = 2.0 * data::paperJacobianWorld(0.1, 0.25, x.z());
  const Eigen::Vector4d e = DJ * (x_d - x), e_rate = DJ * (xd_d - xd);
  const Eigen::VectorXd tau = ctrl.update(x_d, xd_d, x, xd, dt);
  ASSERT_EQ(tau.size(), 4);
  int saturated = 0;
  for (int i = 0; i < 4; ++i) {
    const double u = 3.0 * e(i) + 0.2 * e_rate(i) + 5.0 * e(i) * dt;
    if (std::abs(u) > 0.5) ++saturated;
    EXPECT_NEAR(tau(i), std::clamp(u, -0.5, 0.5), 1e-12) << "wheel " << i;
  }
  EXPECT_GT(saturated, 0);  // the case exercises the limit ...
  EXPECT_LT(saturated, 4);  // ... and the linear range
  EXPECT_THROW(PositionController(paperPlatform(0.0), gains), std::invalid_argument);
}

// Eq. (3) in rate form: the wheel rates are the paper's J(phi) (data::paperJacobianWorld) times
// xd_d + gain (x_d - x_hat); on the reference they are the feedforward alone.
TEST(WheelRateControl, RatesAreTheWorldJacobianTimesTheFeedbackTwist) {
  const data::Platform platform = paperPlatform(2.0);
  const WheelRateController ctrl(platform, 4.0);
  ReferenceSample ref;
  ref.x_world = Eigen::Vector3d(0.3, -0.2, 0.5);
  ref.xd_world = Eigen::Vector3d(0.05, 0.02, 0.1);
  const Eigen::Vector3d x_hat(0.31, -0.19, 0.5 + 2 * std::numbers::pi - 0.01);  // heading wraps
  const Eigen::Vector3d v = ctrl.worldTwist(ref, x_hat);
  EXPECT_NEAR(v.x(), 0.05 + 4.0 * -0.01, 1e-12);
  EXPECT_NEAR(v.y(), 0.02 + 4.0 * -0.01, 1e-12);
  EXPECT_NEAR(v.z(), 0.1 + 4.0 * 0.01, 1e-9);
  const Eigen::Vector4d expected = data::paperJacobianWorld(0.1, 0.25, x_hat.z()) * v;
  const Eigen::VectorXd rates = ctrl.wheelRates(ref, x_hat);
  ASSERT_EQ(rates.size(), 4);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(rates(i), expected(i), 1e-12) << "wheel " << i;
  const Eigen::VectorXd ff = ctrl.wheelRates(ref, ref.x_world);
  const Eigen::Vector4d ff_expected = data::paperJacobianWorld(0.1, 0.25, ref.x_world.z()) * ref.xd_world;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ff(i), ff_expected(i), 1e-12);
  EXPECT_THROW(WheelRateController(platform, -1.0), std::invalid_argument);
  EXPECT_THROW(WheelRateController(platform, std::nan("")), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::controller
