#include <omniloc/data/optiodom.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/kinematics.h>

#include <random>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "support/numeric_jacobian.h"

namespace omniloc::odometry {
namespace {

std::vector<std::vector<data::WheelGeometry>> layouts() {
  return {data::paperLayout(0.1, 0.25),
          data::optiOdomPlatform({"omni4", {0.2, 0.2}, {0.06, 0.061, 0.059, 0.0605}}).layout(),
          // A three-wheel (kiwi) layout with unequal radii.
          {{Eigen::Vector2d(0.2, 0), M_PI / 2, 0, 0.05},
           {Eigen::Vector2d(-0.1, 0.17), M_PI / 2 + 2 * M_PI / 3, 0, 0.051},
           {Eigen::Vector2d(-0.1, -0.17), M_PI / 2 + 4 * M_PI / 3, 0, 0.049}}};
}

// The least-squares increment minimises |dtheta - J xi|^2: central differences of the cost
// vanish at xi, its Jacobian J^+ matches numeric differences of an SVD solve, and it agrees
// with the SVD solution.
TEST(Kinematics, LeastSquaresIncrementMatchesNumericDifferences) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (const auto& wheels : layouts()) {
    const LeastSquaresKinematics kin(wheels);
    const Eigen::MatrixX3d& J = kin.J_wheels_twist();
    auto svdSolve = [&](const Eigen::VectorXd& d) -> Eigen::Vector3d {
      return J.jacobiSvd(Eigen::ComputeThinU | Eigen::ComputeThinV).solve(d);
    };
    for (int trial = 0; trial < 10; ++trial) {
      Eigen::VectorXd dtheta(J.rows());
      for (int i = 0; i < dtheta.size(); ++i) dtheta(i) = n(rng);
      const Eigen::Vector3d xi = kin.bodyIncrement(dtheta);
      EXPECT_LT((xi - svdSolve(dtheta)).norm(), 1e-10);
      const double h = 1e-6;
      const Eigen::MatrixXd grad = test::numericJacobian(
          [&](const Eigen::Vector3d& x) { return (dtheta - J * x).squaredNorm(); }, xi, h);
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(grad(0, a), 0.0, 1e-6 * (1 + dtheta.squaredNorm()));
      const Eigen::MatrixXd J_num = test::numericJacobian(svdSolve, dtheta, h);
      EXPECT_LT((J_num - kin.J_twist_wheels()).norm(), 1e-6);
    }
  }
}

TEST(Kinematics, ResidualVanishesForRigidMotionAndLiesInNullSpace) {
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (const auto& wheels : layouts()) {
    const LeastSquaresKinematics kin(wheels);
    const Eigen::MatrixX3d& J = kin.J_wheels_twist();
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d xi(n(rng), n(rng), n(rng));
      EXPECT_LT(kin.residual(J * xi).norm(), 1e-12 * (J * xi).norm());
      Eigen::VectorXd dtheta(J.rows());
      for (int i = 0; i < dtheta.size(); ++i) dtheta(i) = n(rng);
      EXPECT_LT((J.transpose() * kin.residual(dtheta)).norm(), 1e-10);
    }
  }
  // Paper layout: the residual is along n = [1,-1,1,-1]/2.
  const LeastSquaresKinematics paper(data::paperLayout(0.1, 0.25));
  const Eigen::Vector4d slip(0.3, 0, 0, 0);
  const Eigen::VectorXd e = paper.residual(slip);
  const Eigen::Vector4d nvec(0.5, -0.5, 0.5, -0.5);
  EXPECT_LT((e - nvec * nvec.dot(slip)).norm(), 1e-12);
}

TEST(EncoderDecoder, CountDeltaWrapsAt16Bits) {
  EXPECT_EQ(countDelta(65530, 4, 16), 10);
  EXPECT_EQ(countDelta(4, 65530, 16), -10);
  EXPECT_EQ(countDelta(100, 40, 16), -60);
  EXPECT_EQ(countDelta(-5, 7, 0), 12);
  EXPECT_EQ(countDelta(0, 32767, 16), 32767);
  EXPECT_EQ(countDelta(0, 32768, 16), -32768);
}

// The 4-wheel decoder (SSE2 lanes for counters of up to 52 bits, scalar above) against
// countDelta on random counters of every width: arbitrary start values and upper bits,
// wraps, zero increments, and jumps beyond the wheel-rate limit.
TEST(EncoderDecoder, FourWheelDecodeMatchesCountDeltaAtEveryWidth) {
  std::mt19937_64 rng(7);
  for (int bits : {1, 2, 8, 12, 16, 24, 32, 51, 52, 53, 62}) {  // platform.yaml allows 0..62
    data::Platform p;
    p.wheel_radius_m = 0.1;
    p.half_base_m = 0.25;
    p.encoder_counts_per_rev = 1000;
    p.encoder_bits = bits;
    data::EncoderLog log;
    log.wheel_count = 4;
    const uint64_t mask = (uint64_t{1} << bits) - 1;
    uint64_t c[4];
    for (uint64_t& v : c) v = rng();
    const size_t K = 4000;
    for (size_t k = 0; k < K; ++k) {
      log.t_encoder_s.push_back(0.01 * static_cast<double>(k));
      for (int i = 0; i < 4; ++i) {
        const uint64_t r = rng();
        // Mostly small steps, some zero, some beyond the rate limit (100 rad/s = 159 counts/sample).
        const int64_t step = r % 7 == 0 ? 0 : r % 97 == 0 ? static_cast<int64_t>(rng() >> 1) : static_cast<int64_t>(r % 301) - 150;
        if (k > 0) c[i] += static_cast<uint64_t>(step);
        // Stored values keep arbitrary upper bits: only the low `bits` bits are the counter.
        log.ticks.push_back(static_cast<int64_t>((c[i] & mask) | (r % 3 == 0 ? ~mask : 0)));
      }
    }
    DecodeOptions opt;
    opt.report_only = true;  // increments kept as decoded: compare them all
    const DecodedEncoders dec = decodeEncoders(log, p, opt);
    ASSERT_EQ(dec.size(), K) << bits;
    const double q = p.radPerCount();
    size_t jumps = 0, expected_jumps = 0;
    for (const Glitch& g : dec.glitches) jumps += g.kind == GlitchKind::kJump;
    for (size_t k = 1; k < K; ++k)
      for (int i = 0; i < 4; ++i) {
        const int64_t d = countDelta(log.at(k - 1, i), log.at(k, i), bits);
        ASSERT_EQ(dec.dtheta(i, static_cast<Eigen::Index>(k)), q * static_cast<double>(d)) << bits << " " << k << " " << i;
        expected_jumps += std::abs(static_cast<double>(d)) * q / 0.01 > opt.max_wheel_rate_rad_s;
      }
    EXPECT_EQ(jumps, expected_jumps) << bits;
    if (bits >= 16) {
      EXPECT_GT(expected_jumps, 0u) << bits;
    }
  }
}

}  // namespace
}  // namespace omniloc::odometry
