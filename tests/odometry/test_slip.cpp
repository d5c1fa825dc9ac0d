// Slip detection, wheel identification and slip handling on seeded simulated logs with
// known slip (tests/support/slip_sim.h), and the decoding glitch rules.

#include <omniloc/data/metrics.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

using test::maxPositionError;

using test::fourSlips;

TEST(Slip, FindsInjectedIntervalsAndWheels) {
  int right_wheel = 0, cases = 0;
  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    test::SimOptions o;
    o.seed = seed;
    o.slips = fourSlips();
    const test::SimLog sim = test::simulate(test::simPlatform(), o);
    const OdometryResult r = robustOdometry(test::simPlatform(), sim.log);
    for (const auto& s : r.slips)
      std::printf("seed %u slip %.3f %.3f wheel %d peak %.4f conf %.3f\n", seed, s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad, s.confidence);
    ASSERT_EQ(r.slips.size(), o.slips.size());
    for (size_t e = 0; e < o.slips.size(); ++e) {
      EXPECT_NEAR(r.slips[e].t_start_s, o.slips[e].t_start_s, 0.1);
      EXPECT_NEAR(r.slips[e].t_end_s, o.slips[e].t_end_s, 0.1);
      right_wheel += r.slips[e].wheel == o.slips[e].wheel;
      ++cases;
    }
    OdometryOptions plain;
    plain.slip.enabled = false;
    const double e_plain = maxPositionError(sim.truth, robustOdometry(test::simPlatform(), sim.log, plain).trajectory);
    const double e_robust = maxPositionError(sim.truth, r.trajectory);
    std::printf("max pos error plain %.4f robust %.4f\n", e_plain, e_robust);
    EXPECT_LE(e_robust, 0.5 * e_plain);
  }
  EXPECT_GE(4 * right_wheel, 3 * cases);
}

TEST(Slip, FalseAlarmsInSlipFreeDriving) {
  size_t alarms = 0;
  double minutes = 0;
  for (unsigned seed : {11u, 12u}) {
    test::SimOptions o;
    o.seed = seed;
    o.duration_s = 600;
    const test::SimLog sim = test::simulate(test::simPlatform(), o);
    OdometryOptions opt;
    opt.covariance = false;
    const OdometryResult r = robustOdometry(test::simPlatform(), sim.log, opt);
    for (const auto& s : r.slips) std::printf("false %.3f %.3f wheel %d peak %.5f\n", s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad);
    alarms += r.slips.size();
    minutes += 10;
  }
  std::printf("%zu false intervals in %.0f min\n", alarms, minutes);
  // Design rate 1 per hour: 0.33 expected in 20 min (P(none) = 0.72). Fixed seeds, measured 0: one fails.
  EXPECT_EQ(alarms, 0u);
}

// The null vector of J^T: unit, orthogonal to every rigid motion; the paper's n = [1,-1,1,-1]/2.
TEST(Slip, NullVectorOfPaperAndGeneralLayouts) {
  const auto paper = data::wheelJacobian(data::paperLayout(0.1, 0.25));
  const Eigen::VectorXd n = nullVector(paper);
  EXPECT_LT((n - Eigen::Vector4d(0.5, -0.5, 0.5, -0.5)).cwiseAbs().maxCoeff(), 1e-12);
  std::vector<data::WheelGeometry> general = {{Eigen::Vector2d(0.2, 0.1), 0.3, 0.2, 0.05},
                                              {Eigen::Vector2d(-0.15, 0.2), 2.0, -0.3, 0.052},
                                              {Eigen::Vector2d(-0.1, -0.2), 3.5, 0.0, 0.049},
                                              {Eigen::Vector2d(0.18, -0.12), 5.0, 0.6, 0.05}};
  for (const auto& J : {paper, data::wheelJacobian(general)}) {
    const Eigen::VectorXd g = nullVector(J);
    EXPECT_NEAR(g.norm(), 1.0, 1e-12);
    EXPECT_LT((J.transpose() * g).norm(), 1e-12 * J.norm());
    std::mt19937 rng(9);
    std::normal_distribution<double> N(0.0, 1.0);
    for (int t = 0; t < 20; ++t) {
      const Eigen::Vector3d xi(N(rng), N(rng), N(rng));
      EXPECT_LT(std::abs(g.dot(J * xi)), 1e-12 * (J * xi).norm());
    }
  }
  EXPECT_THROW(nullVector(paper.topRows(3)), std::invalid_argument);
}

// z* is the two-sided normal quantile of alpha = rate * window / 1 h.
TEST(Slip, ThresholdIsTheNormalQuantile) {
  EXPECT_NEAR(slipThreshold(3.6, 0.1), 3.890592, 1e-5);  // alpha = 1e-4
  EXPECT_NEAR(slipThreshold(360, 0.5), 1.959964, 1e-5);  // alpha = 0.05
  EXPECT_THROW(slipThreshold(0.0, 0.1), std::invalid_argument);
}

// Interval ends on a hand-made residual (robot at rest, dtheta_k = s_k n, 100 Hz, W = 10):
// one increment is significant alone above z* sigma = 1.05 mrad (sigma = q / sqrt 6).
DecodedEncoders residualOnly(const std::vector<std::pair<size_t, double>>& s_rad) {
  DecodedEncoders d;
  const size_t K = 300;
  const Eigen::VectorXd n = nullVector(data::wheelJacobian(test::simPlatform().layout()));
  d.dtheta = Eigen::MatrixXd::Zero(4, static_cast<Eigen::Index>(K));
  d.excluded.assign(K, 0);
  for (size_t k = 0; k < K; ++k) d.t_s.push_back(0.01 * static_cast<double>(k)), d.source_sample.push_back(k);
  for (const auto& [k, s] : s_rad) d.dtheta.col(static_cast<Eigen::Index>(k)) = s * n;
  return d;
}

TEST(Slip, EndIsTheLastWindowsChangePointNotBeforeASignificantIncrement) {
  const data::Platform p = test::simPlatform();
  ASSERT_NEAR(slipThreshold(1.0, 0.1) * p.radPerCount() / std::sqrt(6.0), 1.05e-3, 0.01e-3);
  SlipOptions trim;
  trim.change_point_end = false;
  // One interval with either rule: its first increment, its last (default), its last (trim).
  auto ends = [&](const std::vector<std::pair<size_t, double>>& s_rad) {
    const DecodedEncoders d = residualOnly(s_rad);
    const auto s = detectSlip(d, p), t = detectSlip(d, p, trim);
    EXPECT_EQ(s.size(), 1u);
    EXPECT_EQ(t.size(), 1u);
    return s.size() == 1 && t.size() == 1 ? std::make_tuple(s[0].first, s[0].last, t[0].last)
                                          : std::make_tuple(size_t{0}, size_t{0}, size_t{0});
  };
  // A slip of 3 mrad per increment on 100-119 decaying to 0.3 mrad (not significant alone) on
  // 120-139: the windows see the tail up to 145; the change point ends it at 139, the trim at 119.
  std::vector<std::pair<size_t, double>> tail;
  for (size_t k = 100; k < 140; ++k) tail.emplace_back(k, k < 120 ? 3e-3 : 0.3e-3);
  EXPECT_EQ(ends(tail), std::make_tuple(size_t{100}, size_t{139}, size_t{119}));
  // -3 mrad on 100-110, +1.2 mrad (significant alone) at 112, -0.45 mrad at 113 and 114: the
  // windows end at 119 (later ones sum to at most 0.9 mrad); the last one, [110, 119], sums to
  // -2.7 mrad. Its change point is 110, before the significant 112; constrained to b >= 112 it is
  // 114 (gain 2.7^2 / 5 against 2.25^2 / 4 at 113 and 1.8^2 / 3 at 112, in sigma^2).
  std::vector<std::pair<size_t, double>> flip;
  for (size_t k = 100; k <= 110; ++k) flip.emplace_back(k, -3e-3);
  flip.insert(flip.end(), {{112, 1.2e-3}, {113, -0.45e-3}, {114, -0.45e-3}});
  EXPECT_EQ(ends(flip), std::make_tuple(size_t{100}, size_t{114}, size_t{112}));
}

// Rigid motion of a general layout with radius errors inside the tolerance: no slip found.
TEST(Slip, NoSlipForRigidMotionOfGeneralLayout) {
  data::Platform p = test::simPlatform();
  p.wheels = {{Eigen::Vector2d(0.2, 0.1), 0.3, 0.2, 0.05},
              {Eigen::Vector2d(-0.15, 0.2), 2.0, -0.3, 0.052},
              {Eigen::Vector2d(-0.1, -0.2), 3.5, 0.0, 0.049},
              {Eigen::Vector2d(0.18, -0.12), 5.0, 0.6, 0.05}};
  test::SimOptions o;
  o.duration_s = 120;
  o.seed = 17;
  o.radius_sigma = 0.005;
  const test::SimLog sim = test::simulate(p, o);
  OdometryOptions opt;
  opt.covariance = false;
  const OdometryResult r = robustOdometry(p, sim.log, opt);
  EXPECT_TRUE(r.slips.empty());
  // With a spinning wheel the same log does show it, on the right wheel.
  o.slips = {{60.0, 61.0, 2, 1.0, 5.0}};
  const OdometryResult s = robustOdometry(p, test::simulate(p, o).log, opt);
  ASSERT_EQ(s.slips.size(), 1u);
  EXPECT_EQ(s.slips[0].wheel, 2);
  EXPECT_NEAR(s.slips[0].t_start_s, 60.0, 0.1);
  EXPECT_NEAR(s.slips[0].t_end_s, 61.0, 0.1);
}

// Counters wrap at 16 bits from arbitrary start values: decoding gives exactly the increments
// of the same log without wrap.
TEST(Decoding, WrapAt16BitsFromArbitraryStart) {
  test::SimOptions o;
  o.duration_s = 20;
  o.seed = 5;
  data::Platform p16 = test::simPlatform(), p0 = p16;
  p0.encoder_bits = 0;
  const test::SimLog a = test::simulate(p16, o), b = test::simulate(p0, o);
  int wraps = 0;
  for (size_t k = 1; k < a.log.size(); ++k)
    for (int i = 0; i < 4; ++i) wraps += std::abs(a.log.at(k, i) - a.log.at(k - 1, i)) > 32768;
  EXPECT_GT(wraps, 10);
  const DecodedEncoders da = decodeEncoders(a.log, p16), db = decodeEncoders(b.log, p0);
  EXPECT_TRUE(da.glitches.empty());
  EXPECT_EQ((da.dtheta - db.dtheta).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT((da.dtheta - wheelIncrements(b.log, p0)).cwiseAbs().maxCoeff(), 1e-15);
}

// A counter spike, a stuck counter, a repeated and a backwards time stamp: each reported with
// its sample index and handled by its rule, the odometry barely moves.
TEST(Decoding, GlitchesReportedAndHandled) {
  test::SimOptions o;
  o.duration_s = 12;
  o.seed = 7;
  const data::Platform p = test::simPlatform();
  const test::SimLog sim = test::simulate(p, o);
  data::EncoderLog log = sim.log;
  auto tick = [&](size_t k, int i) -> int64_t& { return log.ticks[k * 4 + static_cast<size_t>(i)]; };
  tick(200, 1) = (tick(200, 1) + 20000) % 65536;                    // spike: jumps at 200 and 201
  for (size_t k = 400; k < 450; ++k) tick(k, 2) = tick(399, 2);      // stuck, then resumes at 450
  auto insertRow = [&](size_t at, double t, size_t counts_of) {
    std::vector<int64_t> row(log.ticks.begin() + static_cast<long>(counts_of * 4),
                             log.ticks.begin() + static_cast<long>(counts_of * 4 + 4));
    log.ticks.insert(log.ticks.begin() + static_cast<long>(at * 4), row.begin(), row.end());
    log.t_encoder_s.insert(log.t_encoder_s.begin() + static_cast<long>(at), t);
  };
  insertRow(801, log.t_encoder_s[800] - 0.005, 799);  // stale out-of-order sample at 801
  insertRow(601, log.t_encoder_s[600], 600);          // duplicate of 600 at 601

  const OdometryResult r = robustOdometry(p, log);
  std::vector<std::tuple<GlitchKind, size_t, size_t, int>> got;
  for (const Glitch& g : r.decoded.glitches) got.emplace_back(g.kind, g.sample, g.last_sample, g.wheel);
  std::sort(got.begin(), got.end(), [](const auto& x, const auto& y) { return std::get<1>(x) < std::get<1>(y); });
  const std::vector<std::tuple<GlitchKind, size_t, size_t, int>> want = {
      {GlitchKind::kJump, 200, 200, 1}, {GlitchKind::kJump, 201, 201, 1}, {GlitchKind::kStuck, 400, 449, 2},
      {GlitchKind::kJump, 450, 450, 2}, {GlitchKind::kTimeRepeat, 601, 601, -1},
      {GlitchKind::kTimeBackwards, 802, 802, -1}};
  EXPECT_EQ(got, want);
  EXPECT_EQ(r.decoded.size(), sim.log.size());
  EXPECT_TRUE(r.slips.empty());
  const OdometryResult clean = robustOdometry(p, sim.log);
  const auto& a = r.trajectory.T_world_body.back();
  const auto& b = clean.trajectory.T_world_body.back();
  EXPECT_LT(std::hypot(a.x - b.x, a.y - b.y), 0.005);
  EXPECT_LT(std::abs(a.phi - b.phi), 0.005);
  // Plain least squares through the same glitches (no rules, no slip test) is far off.
  OdometryOptions no_rules;
  no_rules.decode.max_wheel_rate_rad_s = 1e9;
  no_rules.decode.stuck_min_counts = 1e9;
  no_rules.slip.enabled = false;
  const data::Trajectory c = robustOdometry(p, log, no_rules).trajectory;
  ASSERT_EQ(c.size(), clean.trajectory.size());
  EXPECT_GT(maxPositionError(clean.trajectory, c), 0.05);
  EXPECT_LT(maxPositionError(clean.trajectory, r.trajectory), 0.005);
}

}  // namespace
}  // namespace omniloc::odometry
