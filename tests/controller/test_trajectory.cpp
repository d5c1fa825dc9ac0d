#include <omniloc/controller/trajectory.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <gtest/gtest.h>

#include "support/numeric_jacobian.h"

namespace omniloc::controller {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(TrapezoidProfile, TrapezoidAndTriangleDurations) {
  const TrapezoidProfile trapezoid(1.0, 0.5, 1.0);  // reaches 0.5 m/s after 0.25 m
  EXPECT_NEAR(trapezoid.duration_s(), 0.5 + 1.5 + 0.5, 1e-15);
  EXPECT_EQ(trapezoid.peakSpeed(), 0.5);
  const TrapezoidProfile triangle(0.1, 1.0, 1.0);
  EXPECT_NEAR(triangle.duration_s(), 2 * std::sqrt(0.1), 1e-15);
  EXPECT_NEAR(triangle.peakSpeed(), std::sqrt(0.1), 1e-15);
  double s, v, a;
  triangle.evaluate(triangle.duration_s(), s, v, a);
  EXPECT_EQ(s, 0.1);
  EXPECT_EQ(v, 0.0);
  triangle.evaluate(triangle.duration_s() / 2, s, v, a);
  EXPECT_NEAR(s, 0.05, 1e-15);
  const TrapezoidProfile step(0.4, 0.05, kInf);  // constant speed
  EXPECT_EQ(step.duration_s(), 8.0);
  step.evaluate(1e-9, s, v, a);
  EXPECT_EQ(v, 0.05);
  EXPECT_EQ(a, 0.0);
  EXPECT_THROW(TrapezoidProfile(-1.0, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(TrapezoidProfile(1.0, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(TrapezoidProfile(1.0, 1.0, 0.0), std::invalid_argument);
}

// Samples a path densely and checks the limits, continuity, and that the reported velocity
// and acceleration are the derivatives of the pose (central differences).
void checkPath(const Path& path, const MotionLimits& lim) {
  const double h = 1e-4, dt = 2e-3, tol = 1e-9;
  int accel_checked = 0, accel_skipped = 0;
  ReferenceSample prev = path.sample(0.0);
  EXPECT_LT((prev.x_world - path.start()).norm(), 1e-15);
  EXPECT_EQ(prev.xd_world.norm(), 0.0);
  for (double t = h; t < path.duration_s() - h; t += dt) {
    const ReferenceSample r = path.sample(t), m = path.sample(t - h), p = path.sample(t + h);
    ASSERT_LE(r.xd_world.head<2>().norm(), lim.v_max_mps * (1 + tol)) << "t=" << t;
    ASSERT_LE(std::abs(r.xd_world.z()), lim.omega_max_radps * (1 + tol)) << "t=" << t;
    ASSERT_LE(r.xdd_world.head<2>().norm(), lim.a_max_mps2 * (1 + tol)) << "t=" << t;
    ASSERT_LE(std::abs(r.xdd_world.z()), lim.alpha_max_radps2 * (1 + tol)) << "t=" << t;
    // Continuity of pose and velocity between consecutive samples.
    ASSERT_LE((r.x_world - prev.x_world).head<2>().norm(), lim.v_max_mps * dt * (1 + tol));
    ASSERT_LE((r.xd_world - prev.xd_world).head<2>().norm(), lim.a_max_mps2 * dt * (1 + tol));
    prev = r;
    // x is C1 with Lipschitz velocity: the central difference is within a_max * h / 2.
    const Eigen::Vector3d v_num = test::numericDerivative([&](double s) { return path.sample(s).x_world; }, t, h);
    ASSERT_LE((v_num - r.xd_world).head<2>().norm(), lim.a_max_mps2 * h) << "t=" << t;
    ASSERT_LE(std::abs(v_num.z() - r.xd_world.z()), lim.alpha_max_radps2 * h) << "t=" << t;
    // Acceleration jumps at phase switches; away from them the difference is tight.
    if ((p.xdd_world - m.xdd_world).norm() > 1e-3) {
      ++accel_skipped;
      continue;
    }
    ++accel_checked;
    const Eigen::Vector3d a_num = test::numericDerivative([&](double s) { return path.sample(s).xd_world; }, t, h);
    ASSERT_LT((a_num - r.xdd_world).norm(), 1e-6) << "t=" << t;
  }
  EXPECT_GT(accel_checked, 50 * accel_skipped);
  const ReferenceSample end = path.sample(path.duration_s());
  EXPECT_LT((end.x_world - path.end()).norm(), 1e-12);
  EXPECT_EQ(end.xd_world.norm(), 0.0);
  EXPECT_EQ(path.sample(path.duration_s() + 5.0).x_world, path.end());
}

TEST(Path, EverySegmentKindRespectsLimitsAndIsContinuous) {
  const MotionLimits lim{0.3, 0.6, 0.8, 1.5};
  Path path(Eigen::Vector3d(0.5, -0.2, 0.3));
  path.moveTo(Eigen::Vector3d(1.5, 0.4, -0.5), lim)  // translation limits
      .moveTo(Eigen::Vector3d(1.6, 0.4, 2.5), lim)   // rotation limits
      .wait(0.5)
      .spin(-kPi, lim)
      .arc(Eigen::Vector2d(1.0, 0.4), kPi / 2, lim)
      .arc(Eigen::Vector2d(1.0, 0.0), -kPi, lim, true)
      .line(Eigen::Vector2d(0.0, 0.0), lim)
      .square(0.4, lim);
  EXPECT_EQ(path.segmentCount(), 11u);
  checkPath(path, lim);
  EXPECT_LT((path.end() - Eigen::Vector3d(0.0, 0.0, 2.5 - kPi - kPi)).norm(), 1e-12);
}

// A move limited by both axes: the shared profile keeps each within its own bounds.
TEST(Path, SynchronisedMoveRespectsBothAxes) {
  const MotionLimits lim{1.0, 100.0, 1.0, 1.0};
  Path path(Eigen::Vector3d::Zero());
  path.moveTo(Eigen::Vector3d(1.0, 0.0, 0.9), lim);
  checkPath(path, lim);
  // Normalised bounds on s in [0, 1]: V = min(1 / 1, 1 / 0.9), A = min(100 / 1, 1 / 0.9).
  const double A = 1.0 / 0.9;
  EXPECT_NEAR(path.duration_s(), 1.0 / 1.0 + 1.0 / A, 1e-12);
}

TEST(Path, ArcGeometry) {
  const MotionLimits lim{0.2, 0.5, 1.0, 2.0};
  Path path(Eigen::Vector3d(1.0, 0.0, 0.0));
  path.arc(Eigen::Vector2d::Zero(), kPi, lim, true);
  EXPECT_LT((path.end() - Eigen::Vector3d(-1.0, 0.0, kPi)).norm(), 1e-12);
  for (double t = 0; t < path.duration_s(); t += 0.1) {
    const ReferenceSample r = path.sample(t);
    EXPECT_NEAR(r.x_world.head<2>().norm(), 1.0, 1e-12);
    EXPECT_NEAR(std::atan2(r.x_world.y(), r.x_world.x()), r.x_world.z(), 1e-9);
  }
  checkPath(path, lim);
  EXPECT_THROW(Path(Eigen::Vector3d::Zero()).arc(Eigen::Vector2d::Zero(), 1.0, lim),
               std::invalid_argument);
}

TEST(Path, SquareReturnsToStart) {
  const MotionLimits lim{0.2, 0.4, 1.0, 2.0};
  Path path(Eigen::Vector3d(0.1, 0.2, 0.7));
  path.square(0.5, lim);
  EXPECT_EQ(path.segmentCount(), 4u);
  EXPECT_LT((path.end() - path.start()).norm(), 1e-15);
  // Each side: 0.5 m at 0.2 m/s with 0.1 m of ramps: 0.5 / 0.2 + 0.2 / 0.4 s.
  EXPECT_NEAR(path.duration_s(), 4 * (2.5 + 0.5), 1e-12);
  EXPECT_LT((path.sample(3.0).x_world - Eigen::Vector3d(0.6, 0.2, 0.7)).norm(), 1e-12);
  checkPath(path, lim);
}

TEST(Path, PaperExperiments) {
  const Path exp1 = paperExp1(0.05, 0.5);
  EXPECT_LT((exp1.end() - Eigen::Vector3d(0, 0.4, 0)).norm(), 1e-15);
  EXPECT_NEAR(exp1.duration_s(), 0.4 / 0.05 + 0.05 / 0.5, 1e-12);
  const ReferenceSample mid = exp1.sample(4.0);
  EXPECT_NEAR(mid.xd_world.y(), 0.05, 1e-12);
  EXPECT_EQ(mid.xd_world.x(), 0.0);
  EXPECT_EQ(mid.x_world.x(), 0.0);
  checkPath(exp1, {0.05, 0.5, 1.0, 1.0});
  const Path ideal = paperExp1(0.05, kInf);
  EXPECT_EQ(ideal.duration_s(), 8.0);
  EXPECT_NEAR(ideal.sample(1e-6).xd_world.y(), 0.05, 1e-15);

  const Path exp2 = paperExp2();
  EXPECT_LT((exp2.end() - Eigen::Vector3d(0.4, 0.4, 0)).norm(), 1e-15);
  for (double t = 0; t < exp2.duration_s(); t += 0.05) {
    const ReferenceSample r = exp2.sample(t);
    EXPECT_EQ(r.x_world.x(), r.x_world.y());
    EXPECT_EQ(r.x_world.z(), 0.0);
  }
  checkPath(exp2, paperLimits());
}

TEST(Path, RejectsBadInput) {
  const MotionLimits lim;
  Path path(Eigen::Vector3d::Zero());
  EXPECT_THROW(path.sample(-0.1), std::invalid_argument);
  EXPECT_THROW(path.sample(std::nan("")), std::invalid_argument);
  EXPECT_THROW(path.moveTo(Eigen::Vector3d(1, 0, 0), {0.0, 1.0, 1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(path.moveTo(Eigen::Vector3d(1, 0, 0), {1.0, -1.0, 1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(path.moveTo(Eigen::Vector3d(kInf, 0, 0), lim), std::invalid_argument);
  EXPECT_THROW(path.wait(0.0), std::invalid_argument);
  EXPECT_THROW(path.square(-1.0, lim), std::invalid_argument);
  EXPECT_THROW(Path(Eigen::Vector3d(std::nan(""), 0, 0)), std::invalid_argument);
  EXPECT_EQ(path.segmentCount(), 0u);
  EXPECT_EQ(path.duration_s(), 0.0);
}

// pathFromSpec: each kind relative to the start, 0.5 s waits at both ends, errors that name the
// spec and the problem.
TEST(PathFromSpec, KindsAreRelativeToTheStartAndErrorsNameTheSpec) {
  const MotionLimits limits{0.2, 0.5, 1.0, 2.0};
  const Eigen::Vector3d x0(1.0, -2.0, 0.3);
  const Path sq = pathFromSpec("square:0.5", x0, limits);
  Path expected(x0);
  expected.wait(0.5).square(0.5, limits).wait(0.5);
  EXPECT_NEAR(sq.duration_s(), expected.duration_s(), 1e-12);
  EXPECT_NEAR(sq.duration_s(), 1.0 + 4 * (0.5 / 0.2 + 0.2 / 0.5), 1e-9);  // trapezoids: d/v + v/a
  for (double t : {0.0, 0.7, 3.1, 6.0, 9.9, 12.0})
    EXPECT_LT((sq.sample(t).x_world - expected.sample(t).x_world).norm(), 1e-12) << t;
  EXPECT_LT((sq.end() - x0).norm(), 1e-12);
  EXPECT_LT((pathFromSpec("line:0.4,-0.1", x0, limits).end() - (x0 + Eigen::Vector3d(0.4, -0.1, 0))).norm(), 1e-12);
  EXPECT_NEAR(pathFromSpec("spin:90", x0, limits).end().z(), 0.3 + std::numbers::pi / 2, 1e-12);
  EXPECT_LT((pathFromSpec("paper-exp1", x0, limits).end() - (x0 + Eigen::Vector3d(0, 0.4, 0))).norm(), 1e-12);
  EXPECT_LT((pathFromSpec("paper-exp2", x0, limits).end() - (x0 + Eigen::Vector3d(0.4, 0.4, 0))).norm(), 1e-12);
  auto message = [&](const char* spec) {
    try {
      pathFromSpec(spec, x0, limits);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string kinds = " (square:SIDE, line:DX,DY, spin:DEG, paper-exp1, paper-exp2)";
  EXPECT_EQ(message("square"), "path \"square\": square takes 1 number" + kinds);
  EXPECT_EQ(message("square:0.5m"), "path \"square:0.5m\": not a finite number: \"0.5m\"" + kinds);
  EXPECT_EQ(message("line:1"), "path \"line:1\": line takes 2 numbers" + kinds);
  EXPECT_EQ(message("circle:1"), "path \"circle:1\": unknown kind" + kinds);
  EXPECT_EQ(message("square:-1"), "path \"square:-1\": Path::square: side must be > 0, got -1" + kinds);
}

}  // namespace
}  // namespace omniloc::controller
