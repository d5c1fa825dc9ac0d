// The learned residual noise model of the slip test (slip.h) and the motion-capture slip
// reference (slip_reference.h) on seeded simulated logs with known radius errors, eccentric
// wheels and slips (tests/support/slip_sim.h).

#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_reference.h>

#include <cmath>
#include <random>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

using test::fourSlips;

SlipOptions withNoise(SlipNoise kind) {
  SlipOptions o;
  o.noise = kind;
  return o;
}

// Radii off by 1 % (1 sigma) and roller ripple (4 mrad, 10 rollers per wheel) at a real robot's
// speeds (0.1 m/s): the nominal model misses the ripple and false-alarms; the learned one finds
// the bias -n_i eps_i and a floor, keeps the design false-alarm rate, and still finds every
// injected slip.
TEST(SlipNoise, LearnedModelHoldsWhereTheNominalOneFalseAlarms) {
  const data::Platform p = test::simPlatform();
  const Eigen::VectorXd nv = nullVector(data::wheelJacobian(p.layout()));
  size_t nominal_alarms = 0, learned_alarms = 0;
  for (unsigned seed : {21u, 22u, 23u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const test::SimLog sim = test::simulate(p, test::withRipple(test::slowDrive(seed)));
    const DecodedEncoders dec = decodeEncoders(sim.log, p);
    SlipNoiseModel m;
    learned_alarms += detectSlip(dec, p, withNoise(SlipNoise::learned), &m).size();
    nominal_alarms += detectSlip(dec, p, withNoise(SlipNoise::nominal)).size();
    std::printf("%s\n", describe(m).c_str());
    ASSERT_EQ(m.kind, SlipNoise::learned);
    // Only b modulo n is determined (n . R = 0): compare the parts orthogonal to n.
    Eigen::Vector4d bf, bb, truth;
    for (int i = 0; i < 4; ++i) {
      bf(i) = m.bias_forward[i];
      bb(i) = m.bias_backward[i];
      truth(i) = -nv(i) * (sim.radius_m[static_cast<size_t>(i)] / p.wheel_radius_m - 1.0);
    }
    const Eigen::Matrix4d Pn = Eigen::Matrix4d::Identity() - nv * nv.transpose();
    const Eigen::Vector4d pf = Pn * bf, pt = Pn * truth;
    std::printf("bias forward %.6f %.6f %.6f %.6f truth %.6f %.6f %.6f %.6f\n", pf(0), pf(1), pf(2), pf(3), pt(0), pt(1),
                pt(2), pt(3));
    EXPECT_LT((Pn * (bf - truth)).cwiseAbs().maxCoeff(), 4e-4);
    EXPECT_LT((Pn * (bb - truth)).cwiseAbs().maxCoeff(), 4e-4);
    // The ripple over a 0.1 s window: 4 mrad sin(10 u + psi) differenced, 0.5 per wheel
    // through n: a few mrad, far above quantisation (0.25 mrad).
    EXPECT_GT(std::sqrt(m.knot_var.back()), 1e-3);
    EXPECT_LT(std::sqrt(m.knot_var.back()), 6e-3);
  }
  std::printf("30 min slip-free: nominal %zu intervals, learned %zu\n", nominal_alarms, learned_alarms);
  EXPECT_GE(nominal_alarms, 20u);
  EXPECT_LE(learned_alarms, 2u);  // design: 0.5 in 30 min

  for (unsigned seed : {1u, 2u, 3u}) {
    SCOPED_TRACE("slips, seed " + std::to_string(seed));
    test::SimOptions o = test::withRipple({});  // at the default speeds: the skids are visible
    o.seed = seed;
    o.slips = fourSlips();
    const test::SimLog sim = test::simulate(p, o);
    const std::vector<SlipInterval> found = detectSlip(decodeEncoders(sim.log, p), p, withNoise(SlipNoise::learned));
    ASSERT_EQ(found.size(), o.slips.size());
    for (size_t e = 0; e < found.size(); ++e) {
      EXPECT_NEAR(found[e].t_start_s, o.slips[e].t_start_s, 0.1);
      EXPECT_NEAR(found[e].t_end_s, o.slips[e].t_end_s, 0.15);
    }
  }
}

// Without eccentricity and with the radii known, the learned model stays at the quantisation
// floor and finds the slips as the nominal one does.
TEST(SlipNoise, IdealWheelsLearnTheQuantisationFloor) {
  const data::Platform p = test::simPlatform();
  test::SimOptions o;
  o.seed = 5;
  o.radius_sigma = 0;
  o.slips = fourSlips();
  const test::SimLog sim = test::simulate(p, o);
  const DecodedEncoders dec = decodeEncoders(sim.log, p);
  SlipNoiseModel m;
  const auto learned = detectSlip(dec, p, withNoise(SlipNoise::learned), &m);
  const auto nominal = detectSlip(dec, p, withNoise(SlipNoise::nominal));
  std::printf("%s\n", describe(m).c_str());
  EXPECT_LT(std::sqrt(m.knot_var.back()), 0.5 * std::sqrt(m.quantisation_var));
  for (int i = 0; i < 4; ++i) EXPECT_LT(std::abs(m.bias_forward[i]) + std::abs(m.bias_backward[i]), 5e-5);
  ASSERT_EQ(learned.size(), 4u);
  ASSERT_EQ(nominal.size(), 4u);
  for (size_t e = 0; e < 4; ++e) EXPECT_NEAR(learned[e].t_start_s, nominal[e].t_start_s, 0.02);
}

// The streaming learner equals slipNoiseModel on the same increments; with max_windows it keeps
// only the latest windows (within 10 % above the bound), and its fit is that of a fresh learner
// fed just those windows' increments.
TEST(SlipNoise, LearnerMatchesTheBatchFitAndBoundsItsHistory) {
  const data::Platform p = test::simPlatform();
  const DecodedEncoders dec = decodeEncoders(test::simulate(p, test::withRipple(test::slowDrive(21))).log, p);
  const SlipOptions so = withNoise(SlipNoise::learned);
  const SlipNoiseModel batch = slipNoiseModel(dec, p, so);
  const long W = 10;  // 0.1 s at the generator's 100 Hz
  const auto K = static_cast<Eigen::Index>(dec.size());
  SlipNoiseLearner all(p, so, W, 0.1), bounded(p, so, W, 0.1, 1000);
  auto excluded = [&](Eigen::Index k) { return dec.excluded[static_cast<size_t>(k)] != 0; };
  for (Eigen::Index k = 1; k < K; ++k) all.add(&dec.dtheta(0, k), excluded(k)), bounded.add(&dec.dtheta(0, k), excluded(k));
  const SlipNoiseModel m = all.fit();
  ASSERT_EQ(batch.kind, SlipNoise::learned);
  EXPECT_EQ(m.windows, batch.windows);
  EXPECT_EQ(m.knot_var, batch.knot_var);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.bias_forward[i], batch.bias_forward[i]);
  const size_t kept = bounded.windows();
  EXPECT_GE(kept, 1000u);
  EXPECT_LE(kept, 1100u);
  std::vector<Eigen::Index> clean;  // first increment of each complete window without a glitch
  for (Eigen::Index a = 1; a + W - 1 < K; a += W) {
    bool ok = true;
    for (Eigen::Index k = a; k < a + W; ++k) ok = ok && !excluded(k);
    if (ok) clean.push_back(a);
  }
  ASSERT_EQ(all.windows(), clean.size());
  SlipNoiseLearner fresh(p, so, W, 0.1);
  for (Eigen::Index k = clean[clean.size() - kept]; k < K; ++k) fresh.add(&dec.dtheta(0, k), excluded(k));
  const SlipNoiseModel b = bounded.fit(), f = fresh.fit();
  EXPECT_EQ(b.windows, kept);
  EXPECT_EQ(b.knot_var, f.knot_var);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(b.bias_backward[i], f.bias_backward[i]);
}

TEST(SlipNoise, ShortLogsFallBackToNominalAndSayWhy) {
  const data::Platform p = test::simPlatform();
  test::SimOptions o;
  o.duration_s = 2;
  const test::SimLog sim = test::simulate(p, o);
  SlipNoiseModel m;
  detectSlip(decodeEncoders(sim.log, p), p, withNoise(SlipNoise::learned), &m);
  EXPECT_EQ(m.kind, SlipNoise::nominal);
  EXPECT_NE(m.note.find("fewer than 40"), std::string::npos) << m.note;
  EXPECT_NE(describe(m).find("nominal"), std::string::npos);
}

// The default, automatic: the nominal model where it holds, the learned one where the nominal
// test would false-alarm at more than ten times the stated rate (as the learned model predicts).
// Roller ripple at a real robot's speed and at the default speeds: learned. Ideal wheels and the
// physics simulator's calibration recording (SlipSim.AutomaticNoiseIsNominalOnThePhysicsSimulator): nominal. On the kinematic benchmark's training
// seeds (radii 1.5 % off) the logs it sends to the learned model are those where the nominal
// test raises false intervals.
TEST(SlipNoise, AutomaticKeepsTheNominalModelWhereItHolds) {
  const data::Platform p = test::simPlatform();
  const SlipOptions automatic = withNoise(SlipNoise::automatic);
  auto model = [&](const data::Platform& pl, const data::EncoderLog& log) {
    const SlipNoiseModel m = slipNoiseModel(decodeEncoders(log, pl), pl, automatic);
    std::printf("%s\n", m.note.c_str());
    return m;
  };
  for (unsigned seed : {21u, 22u, 23u, 1u, 2u, 3u}) {
    SCOPED_TRACE("ripple, seed " + std::to_string(seed));
    test::SimOptions o = test::slowDrive(seed);
    if (seed <= 20) {
      o = test::SimOptions{};
      o.seed = seed;
      o.slips = fourSlips();
    }
    const SlipNoiseModel m = model(p, test::simulate(p, test::withRipple(o)).log);
    // Measured 2026-12-22: 2675-5463 times at 0.1 m/s, 75-289 at the default speeds.
    EXPECT_EQ(m.kind, SlipNoise::learned);
    EXPECT_GT(m.nominal_alarm_ratio, seed > 20 ? 2000.0 : 55.0);
  }
  test::SimOptions ideal;
  ideal.seed = 5;
  ideal.radius_sigma = 0;
  ideal.slips = fourSlips();
  EXPECT_EQ(model(p, test::simulate(p, ideal).log).kind, SlipNoise::nominal);
  size_t logs[2] = {0, 0}, false_intervals[2] = {0, 0};
  for (unsigned seed = 120; seed < 400; ++seed) {
    std::vector<test::SlipEvent> events;
    const test::SimLog sim = test::benchmarkLog(p, seed, events);
    const DecodedEncoders dec = decodeEncoders(sim.log, p);
    const bool learned = slipNoiseModel(dec, p, automatic).kind == SlipNoise::learned;
    const std::vector<SlipInterval> slips = detectSlip(dec, p, withNoise(SlipNoise::nominal));
    size_t matched = 0;
    for (const test::SlipEvent& e : events) matched += test::matchingInterval(slips, e) != nullptr;
    ++logs[learned];
    false_intervals[learned] += slips.size() - matched;
  }
  std::printf("benchmark seeds 120-399: learned on %zu logs, nominal's false intervals %.2f per log there, %.2f on "
              "the other %zu\n",
              logs[1], static_cast<double>(false_intervals[1]) / logs[1], static_cast<double>(false_intervals[0]) / logs[0],
              logs[0]);
  // Measured 2026-12-22: learned on 25 logs, 7.00 false intervals per log there, 0.16 elsewhere.
  EXPECT_EQ(logs[0] + logs[1], 280u);
  EXPECT_GE(logs[1], 19u);
  EXPECT_LE(logs[1], 31u);
  EXPECT_GT(static_cast<double>(false_intervals[1]) / logs[1], 5.0);
  EXPECT_LT(static_cast<double>(false_intervals[0]) / logs[0], 0.21);
}

// The reference: truth on a clock 0.13 s late with 0.3 mm noise; the offset is found and the
// four injected slips are the reference's events, with their wheels; nothing else is.
TEST(SlipReference, FindsInjectedSlipsAndTheClockOffset) {
  const data::Platform p = test::simPlatform();
  for (unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    test::SimOptions o;
    o.seed = seed;
    o.slips = fourSlips();
    const test::SimLog sim = test::simulate(p, o);
    data::Trajectory mocap = sim.truth;
    std::mt19937 rng(seed);
    std::normal_distribution<double> N(0.0, 3e-4);
    for (size_t k = 0; k < mocap.size(); ++k) {
      mocap.t_s[k] += 0.13;
      mocap.T_world_body[k].x += N(rng);
      mocap.T_world_body[k].y += N(rng);
    }
    const DecodedEncoders dec = decodeEncoders(sim.log, p);
    const ReferenceSlip ref = referenceSlip(dec, mocap, p);
    for (const ReferenceSlipEvent& e : ref.events)
      std::printf("reference %.2f-%.2f wheel %d z %.1f slip %.4f\n", e.t_start_s, e.t_end_s, e.wheel + 1, e.z, e.slip_rad);
    EXPECT_NEAR(ref.clock_offset_s, 0.13, 0.003);
    ASSERT_EQ(ref.events.size(), o.slips.size());
    for (size_t e = 0; e < o.slips.size(); ++e) {
      EXPECT_EQ(ref.events[e].wheel, o.slips[e].wheel);
      EXPECT_TRUE(ref.events[e].single_wheel);
      EXPECT_NEAR(ref.events[e].t_start_s, o.slips[e].t_start_s, 0.1);
      EXPECT_NEAR(ref.events[e].t_end_s, o.slips[e].t_end_s, 0.1);
      if (o.slips[e].extra_rate_rad_s != 0) {
        EXPECT_EQ(ref.events[e].z > 0, o.slips[e].extra_rate_rad_s > 0) << "a spin turns the wheel ahead";
      }
    }
    const SlipDetectionScore s = scoreSlipDetection(ref, detectSlip(dec, p));
    EXPECT_EQ(s.events, 4u);
    EXPECT_EQ(s.wheel_events, 4u);
    EXPECT_EQ(s.detected, 4u);
    EXPECT_GE(s.agreed, 3u);
    EXPECT_GT(s.driving_s, 58.5);
    EXPECT_LE(s.driving_s, 60.0);
    EXPECT_GT(s.flagged_s, 4.0);
    EXPECT_LT(s.flagged_s, 6.0);
  }
}

}  // namespace
}  // namespace omniloc::odometry
