// fusion/calibration_policy.h directly: which recordings exclude slip, the widened intervals,
// the offset-only options, and the --slip auto fallback (more than half of the segments left
// out, or too few left) against calibrate() run by hand on a simulated recording.

#include <omniloc/fusion/calibration_policy.h>

#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "support/slip_sim.h"

namespace omniloc::fusion {
namespace {

TEST(CalibrationPolicy, WhichRecordingsExcludeSlip) {
  for (int wheels : {3, 4}) {
    for (Objective o : {Objective::kSegments, Objective::kTrajectory}) {
      EXPECT_TRUE(excludesSlip(SlipHandling::kExclude, o, wheels));
      EXPECT_FALSE(excludesSlip(SlipHandling::kKeep, o, wheels));
    }
  }
  EXPECT_TRUE(excludesSlip(SlipHandling::kAuto, Objective::kSegments, 4));
  EXPECT_FALSE(excludesSlip(SlipHandling::kAuto, Objective::kTrajectory, 4));  // false alarms fragment its chains
  EXPECT_FALSE(excludesSlip(SlipHandling::kAuto, Objective::kSegments, 3));    // no slip detection
}

TEST(CalibrationPolicy, IntervalsWidenedByTheMarginAndOffsetOnly) {
  std::vector<odometry::SlipInterval> slips(2);
  slips[0].t_start_s = 1.25, slips[0].t_end_s = 1.5;
  slips[1].t_start_s = 7.0, slips[1].t_end_s = 7.125;
  const std::vector<TimeInterval> wide = slipExclusions(slips, 0.25);
  ASSERT_EQ(wide.size(), 2u);
  EXPECT_EQ(wide[0].t_start_s, 1.0);
  EXPECT_EQ(wide[0].t_end_s, 1.75);
  EXPECT_EQ(wide[1].t_start_s, 6.75);
  EXPECT_EQ(wide[1].t_end_s, 7.375);
  const std::vector<TimeInterval> as_detected = slipExclusions(slips, 0.0);  // replay
  EXPECT_EQ(as_detected[1].t_start_s, 7.0);
  EXPECT_EQ(as_detected[1].t_end_s, 7.125);

  CalibrationOptions o;
  o.estimate_reverse_radii = true;
  const CalibrationOptions off = offsetOnly(o);
  EXPECT_FALSE(off.estimate_radii);
  EXPECT_FALSE(off.estimate_half_base);
  EXPECT_FALSE(off.estimate_roller_angle);
  EXPECT_TRUE(off.estimate_reverse_radii);  // the rest as given
  EXPECT_EQ(off.segment_s, o.segment_s);
}

// 48 s at 200 Hz with a camera-like reference at 30 Hz (0.1 mm / 0.01 deg, encoder clock).
class SlipFallback : public ::testing::Test {
 protected:
  void SetUp() override {
    test::SimOptions o;
    o.duration_s = 48;
    o.rate_hz = 200;
    o.radius_sigma = 0.004;
    o.seed = 31;
    sim_ = test::simulate(test::simPlatform(), o);
    std::mt19937 rng(5);
    std::normal_distribution<double> N(0.0, 1.0);
    for (double t = 0.05; t < o.duration_s - 0.05; t += 1.0 / 30) {
      mrpt::math::TPose2D p;
      ASSERT_TRUE(data::interpolate(sim_.truth, t, p));
      p.x += 1e-4 * N(rng), p.y += 1e-4 * N(rng), p.phi += 0.01 * M_PI / 180 * N(rng);
      reference_.push_back(t, p);
    }
  }
  CalibrationRecording recording(std::vector<TimeInterval> excluded) const {
    return {"sim", &sim_.log, reference_, false, 0.0, std::move(excluded)};
  }
  test::SimLog sim_;
  data::Trajectory reference_;
};

TEST_F(SlipFallback, AutoKeepsAnExclusionOfFewSegments) {
  const std::vector<CalibrationRecording> recs{recording({{3.0, 3.2}, {11.0, 11.4}})};
  const CalibrationResult direct = calibrate(test::simPlatform(), recs, {});
  ASSERT_GT(direct.segments_excluded, 0);
  size_t calls = 0;
  const SlipPolicyResult p =
      calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kAuto, [&](size_t) { ++calls; });
  EXPECT_FALSE(p.exclusion_dropped);
  EXPECT_EQ(calls, 0u);
  EXPECT_EQ(p.result.segments_excluded, direct.segments_excluded);
  EXPECT_EQ(p.result.calibration.wheel_radii_m, direct.calibration.wheel_radii_m);
}

TEST_F(SlipFallback, AutoDropsAnExclusionOfMoreThanHalf) {
  const std::vector<CalibrationRecording> recs{recording({{0.0, 26.0}})};
  const CalibrationResult excluded = calibrate(test::simPlatform(), recs, {});
  ASSERT_GT(excluded.segments_excluded, excluded.segments);
  const CalibrationResult kept = calibrate(test::simPlatform(), {recording({})}, {});
  size_t told = 0;
  const SlipPolicyResult p =
      calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kAuto, [&](size_t n) { told = n; });
  EXPECT_TRUE(p.exclusion_dropped);
  EXPECT_EQ(p.intervals_dropped, 1u);
  EXPECT_EQ(told, 1u);
  EXPECT_EQ(p.result.segments_excluded, 0);
  EXPECT_EQ(p.result.calibration.wheel_radii_m, kept.calibration.wheel_radii_m);
  // --slip exclude holds to the exclusion.
  const SlipPolicyResult x = calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kExclude);
  EXPECT_FALSE(x.exclusion_dropped);
  EXPECT_EQ(x.result.calibration.wheel_radii_m, excluded.calibration.wheel_radii_m);
}

TEST_F(SlipFallback, AutoDropsAnExclusionThatLeavesTooFew) {
  const std::vector<CalibrationRecording> recs{recording({{0.0, 48.0}})};
  EXPECT_THROW(calibrate(test::simPlatform(), recs, {}), std::invalid_argument);
  EXPECT_THROW(calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kExclude), std::invalid_argument);
  EXPECT_THROW(calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kKeep), std::invalid_argument);
  const SlipPolicyResult p = calibrateWithSlipPolicy(test::simPlatform(), recs, {}, SlipHandling::kAuto);
  EXPECT_TRUE(p.exclusion_dropped);
  EXPECT_EQ(p.result.calibration.wheel_radii_m, calibrate(test::simPlatform(), {recording({})}, {}).calibration.wheel_radii_m);
}

}  // namespace
}  // namespace omniloc::fusion
