#include <omniloc/controller/pid.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

namespace omniloc::controller {
namespace {

// Eq. (4) with rectangle-rule integration, unsaturated: the output matches the sum computed
// by hand.
TEST(Pid, MatchesEq4WhenUnsaturated) {
  Pid pid({2.0, 0.5, 10.0});
  const double dt = 0.001;
  const double errors[] = {0.1, -0.05, 0.2, 0.0, 0.3};
  const double rates[] = {1.0, -2.0, 0.5, 0.0, -1.0};
  double integral = 0.0;
  for (int k = 0; k < 5; ++k) {
    integral += errors[k] * dt;
    const double expected = 2.0 * errors[k] + 0.5 * rates[k] + 10.0 * integral;
    EXPECT_NEAR(pid.update(errors[k], rates[k], dt), expected, 1e-15);
    EXPECT_FALSE(pid.saturated());
  }
  EXPECT_NEAR(pid.integral(), integral, 1e-15);
  pid.reset();
  EXPECT_EQ(pid.integral(), 0.0);
  EXPECT_EQ(pid.update(0.1, 0.0, dt), 2.0 * 0.1 + 10.0 * 0.1 * dt);
}

TEST(Pid, OutputIsLimitedBothWays) {
  Pid pid({10.0, 0.0, 0.0, 3.0});
  EXPECT_EQ(pid.update(1.0, 0.0, 0.001), 3.0);
  EXPECT_TRUE(pid.saturated());
  EXPECT_EQ(pid.update(-1.0, 0.0, 0.001), -3.0);
  EXPECT_TRUE(pid.saturated());
  EXPECT_EQ(pid.update(0.2, 0.0, 0.001), 2.0);
  EXPECT_FALSE(pid.saturated());
}

// A long saturated phase must not wind the integrator up: when the error reverses, the
// output follows at once. A naive integrator (computed alongside) stays saturated.
TEST(Pid, ConditionalIntegrationPreventsWindup) {
  const PidGains gains{1.0, 0.0, 1.0, 2.0};
  Pid pid(gains);
  const double dt = 0.01;
  double naive_integral = 0.0;
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(pid.update(5.0, 0.0, dt), 2.0);
    naive_integral += 5.0 * dt;
  }
  EXPECT_EQ(pid.integral(), 0.0);  // saturated by kp * e alone from the first step
  const double naive = std::clamp(-0.5 + naive_integral - 0.5 * dt, -2.0, 2.0);
  EXPECT_EQ(naive, 2.0);
  const double u = pid.update(-0.5, 0.0, dt);
  EXPECT_NEAR(u, -0.5 - 0.5 * dt, 1e-15);
  EXPECT_LT(u, 0.0);
}

// While saturated, integration that reduces the output is kept; integration into the
// saturation is not.
TEST(Pid, IntegratesOnlyOutOfSaturation) {
  Pid pid({1.0, 1.0, 1.0, 1.0});
  EXPECT_EQ(pid.update(0.5, 0.0, 1.0), 1.0);  // 0.5 + 0.5: exactly at the limit
  EXPECT_EQ(pid.integral(), 0.5);
  EXPECT_FALSE(pid.saturated());
  // Saturated by the rate term, error negative: the integral shrinks.
  EXPECT_EQ(pid.update(-0.1, 2.0, 1.0), 1.0);
  EXPECT_TRUE(pid.saturated());
  EXPECT_NEAR(pid.integral(), 0.4, 1e-15);
  // Saturated, error positive: the integral is frozen.
  EXPECT_EQ(pid.update(0.1, 2.0, 1.0), 1.0);
  EXPECT_NEAR(pid.integral(), 0.4, 1e-15);
}

TEST(Pid, IntegralStateIsBounded) {
  Pid pid({0.0, 0.0, 1.0, 100.0, 0.5});
  for (int k = 0; k < 1000; ++k) pid.update(1.0, 0.0, 0.01);
  EXPECT_EQ(pid.integral(), 0.5);
  EXPECT_EQ(pid.update(1.0, 0.0, 0.01), 0.5);
  for (int k = 0; k < 1000; ++k) pid.update(-1.0, 0.0, 0.01);
  EXPECT_EQ(pid.integral(), -0.5);
}

TEST(Pid, RejectsBadInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(Pid({-1.0, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(Pid({1.0, nan, 0.0}), std::invalid_argument);
  EXPECT_THROW(Pid({1.0, 0.0, 0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(Pid({1.0, 0.0, 0.0, 1.0, -1.0}), std::invalid_argument);
  Pid pid({1.0, 0.0, 0.0});
  EXPECT_THROW(pid.update(1.0, 0.0, 0.0), std::invalid_argument);
  EXPECT_THROW(pid.update(1.0, 0.0, -0.001), std::invalid_argument);
  EXPECT_THROW(pid.update(nan, 0.0, 0.001), std::invalid_argument);
  EXPECT_THROW(pid.update(0.0, std::numeric_limits<double>::infinity(), 0.001),
               std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::controller
