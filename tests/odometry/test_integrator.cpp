#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/travel_model.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <mrpt/poses/CPose2D.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "support/legacy_se2.h"
#include "support/optiodom_runs.h"

namespace omniloc::odometry {
namespace {

using mrpt::math::TPose2D;

TEST(Integrator, ArcMatchesFineEulerIntegration) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const TPose2D start(u(rng), u(rng), 3 * u(rng));
    const Eigen::Vector3d xi(u(rng), u(rng), trial == 0 ? 0.0 : (trial == 1 ? 1e-7 : 2 * u(rng)));
    const TPose2D arc = composeArc(start, xi);
    // Euler with 200000 steps of the constant body twist.
    const int steps = 200000;
    double x = start.x, y = start.y, phi = start.phi;
    for (int s = 0; s < steps; ++s) {
      const double mid = phi + 0.5 * xi.z() / steps;  // midpoint rule, O(h^2)
      x += (std::cos(mid) * xi.x() - std::sin(mid) * xi.y()) / steps;
      y += (std::sin(mid) * xi.x() + std::cos(mid) * xi.y()) / steps;
      phi += xi.z() / steps;
    }
    EXPECT_NEAR(arc.x, x, 1e-9);
    EXPECT_NEAR(arc.y, y, 1e-9);
    EXPECT_NEAR(arc.phi, phi, 1e-9);  // rounding of 200000 additions
  }
}

// Cross-check against the matrix exponential of the se(2) generator (MRPT's SE<2>::exp is not
// the group exponential: it returns (x, y, phi) unchanged).
TEST(Integrator, ArcMatchesMatrixExponential) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 50; ++trial) {
    const TPose2D start(u(rng), u(rng), u(rng));
    const double a = trial < 5 ? std::pow(10.0, -trial - 3) : u(rng);  // tiny angles too
    const Eigen::Vector3d xi(u(rng), u(rng), a);
    Eigen::Matrix3d X;
    X << 0, -a, xi.x(), a, 0, xi.y(), 0, 0, 0;
    const Eigen::Matrix3d E = X.exp();
    const mrpt::poses::CPose2D ref = mrpt::poses::CPose2D(start) + mrpt::poses::CPose2D(E(0, 2), E(1, 2), a);
    const TPose2D arc = composeArc(start, xi);
    EXPECT_NEAR(arc.x, ref.x(), 1e-12);
    EXPECT_NEAR(arc.y, ref.y(), 1e-12);
    EXPECT_NEAR(std::remainder(arc.phi - ref.phi(), 2 * M_PI), 0.0, 1e-12);
  }
}

// Constant wheel rates that realise a body twist (v, 0, w) trace a circle of radius v / w.
TEST(Integrator, DeadReckonsCircleFromEncoderCounts) {
  data::Platform p;
  p.wheel_radius_m = 0.1;
  p.half_base_m = 0.25;
  p.encoder_counts_per_rev = 1e6;  // fine counts: quantisation far below the tolerance
  p.encoder_bits = 16;             // and wrapping on the way
  const Eigen::MatrixX3d J = data::wheelJacobian(p.layout());
  const double v = 0.5, w = 0.5, dt = 0.001;
  const int n = static_cast<int>(2 * M_PI / w / dt);  // one full turn
  data::EncoderLog log;
  log.wheel_count = 4;
  for (int k = 0; k <= n; ++k) {
    log.t_encoder_s.push_back(k * dt);
    const Eigen::VectorXd theta = J * Eigen::Vector3d(v, 0, w) * (k * dt);
    for (int i = 0; i < 4; ++i) {
      const auto c = static_cast<int64_t>(std::llround(theta(i) / p.radPerCount()));
      log.ticks.push_back(((c % 65536) + 65536) % 65536);
    }
  }
  const data::Trajectory t = deadReckon(p, log);
  const double R = v / w;
  for (size_t k = 0; k < t.size(); k += 500) {
    const double s = t.t_s[k] * w;
    EXPECT_NEAR(t.T_world_body[k].x, R * std::sin(s), 1e-5);
    EXPECT_NEAR(t.T_world_body[k].y, R * (1 - std::cos(s)), 1e-5);
    EXPECT_NEAR(t.T_world_body[k].phi, s, 1e-5);
  }
}

TEST(Integrator, AnchorPassesThroughPose) {
  data::Trajectory odo;
  for (int k = 0; k <= 10; ++k) odo.push_back(k * 0.1, composeArc({0, 0, 0}, Eigen::Vector3d(0.1 * k, 0, 0.05 * k)));
  const TPose2D anchor(1.0, 2.0, 0.5);
  const data::Trajectory a = anchorAt(odo, 0.35, anchor);
  TPose2D p;
  ASSERT_TRUE(data::interpolate(a, 0.35, p));
  EXPECT_NEAR(p.x, 1.0, 1e-3);  // interpolation between samples: chord error only
  EXPECT_NEAR(p.phi, 0.5, 1e-12);
  const data::Trajectory b = anchorAt(odo, 0.3, anchor);
  EXPECT_NEAR(b.T_world_body[3].x, 1.0, 1e-12);
  EXPECT_NEAR(b.T_world_body[3].y, 2.0, 1e-12);
  EXPECT_THROW(anchorAt(odo, 2.0, anchor), std::invalid_argument);
}

// deadReckon on the bundled real runs against the same loop with the composeArc that se2.h
// replaced (series below |a| = 1e-4): the trajectories agree within 1e-12 m (rad).
TEST(Integrator, DeadReckoningAgreesWithTheReplacedComposeArcWithin1e12) {
  test::TempDir dir;
  for (const auto& folder : test::importOptiOdomRuns(dir.path())) {
    const data::Dataset d = data::loadDataset(folder);
    const data::Trajectory now = deadReckon(d.platform, d.encoders);
    const LeastSquaresKinematics kin(d.platform.layout());
    Eigen::MatrixXd dtheta = wheelIncrements(d.encoders, d.platform);
    TravelModel(d.platform).applyAll(d.encoders.t_encoder_s, dtheta);
    double pose[3] = {0, 0, 0}, worst = 0;
    ASSERT_EQ(now.size(), d.encoders.size());
    for (size_t k = 1; k < now.size(); ++k) {
      double next[3];
      test::legacy::composeArcOdometry(pose[0], pose[1], pose[2], kin.bodyIncrement(dtheta.col(static_cast<Eigen::Index>(k))), next);
      std::copy(next, next + 3, pose);
      const TPose2D& p = now.T_world_body[k];
      worst = std::max({worst, std::abs(p.x - pose[0]), std::abs(p.y - pose[1]), std::abs(p.phi - pose[2])});
    }
    std::printf("%s: %zu samples, max |new - old| %.3g\n", folder.filename().c_str(), now.size(), worst);
    EXPECT_LE(worst, 1e-12) << folder;
  }
}

}  // namespace
}  // namespace omniloc::odometry
