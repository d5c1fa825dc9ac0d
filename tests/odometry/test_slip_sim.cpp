// Slip intervals on the simulator's physics (issue 3 acceptance): the `calibration` scenario's
// four slip events against truth.json's detectable slip intervals (sim/simulator.h,
// SlipTruthParams), and false intervals on slip-free simulated driving. Encoders only.

#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/sim/simulator.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

namespace omniloc::odometry {
namespace {

// README: starts within 0.005 s and ends within 0.055 s of the detectable intervals (measured -0.005 s and
// +0.055 s at worst); bounds 0.0065 / 0.065 s.
TEST(SlipSim, CalibrationScenarioIntervalsStartWithin5msEndWithin55ms) {
  const sim::ScenarioConfig c = sim::makeScenario("calibration", 1);
  const sim::SimResult r = sim::simulate(c);
  OdometryResult o;
  fusedOdometry(c.nominal, r.encoders, {}, o);  // replay without video: wheels from the history
  for (const sim::Interval& s : r.slips) std::printf("plant slip    %.3f-%.3f wheel %d\n", s.t_start_s, s.t_end_s, s.index);
  for (const sim::Interval& s : r.detectable_slips)
    std::printf("detectable    %.3f-%.3f wheel %d\n", s.t_start_s, s.t_end_s, s.index);
  for (const SlipInterval& s : o.slips)
    std::printf("detected      %.3f-%.3f wheel %d (confidence %.3f)\n", s.t_start_s, s.t_end_s, s.wheel + 1, s.confidence);
  ASSERT_EQ(r.detectable_slips.size(), 4u);
  EXPECT_EQ(o.slips.size(), r.detectable_slips.size());  // no false interval
  int right_wheel = 0;
  for (const sim::Interval& truth : r.detectable_slips) {
    // The detected interval overlapping the truth interval most.
    const SlipInterval* best = nullptr;
    double best_overlap = 0;
    for (const SlipInterval& s : o.slips) {
      const double overlap = std::min(s.t_end_s, truth.t_end_s) - std::max(s.t_start_s, truth.t_start_s);
      if (overlap > best_overlap) best_overlap = overlap, best = &s;
    }
    ASSERT_NE(best, nullptr) << "truth " << truth.t_start_s << "-" << truth.t_end_s << " not found";
    EXPECT_NEAR(best->t_start_s, truth.t_start_s, 0.0065) << "wheel " << truth.index;
    EXPECT_NEAR(best->t_end_s, truth.t_end_s, 0.065) << "wheel " << truth.index;
    std::printf("truth wheel %d: start %+.3f s, end %+.3f s, named wheel %d\n", truth.index,
                best->t_start_s - truth.t_start_s, best->t_end_s - truth.t_end_s, best->wheel + 1);
    right_wheel += best->wheel + 1 == truth.index;
  }
  EXPECT_GE(right_wheel, 3);
  // For comparison (docs/odometry-speed.md): the single-increment trim alone ends earlier.
  OdometryOptions trim;
  trim.slip.change_point_end = false;
  OdometryResult t;
  fusedOdometry(c.nominal, r.encoders, trim, t);
  ASSERT_EQ(t.slips.size(), o.slips.size());
  for (size_t k = 0; k < t.slips.size(); ++k) {
    std::printf("trim only     %.3f-%.3f wheel %d\n", t.slips[k].t_start_s, t.slips[k].t_end_s, t.slips[k].wheel + 1);
    EXPECT_LE(t.slips[k].t_end_s, o.slips[k].t_end_s);
  }
  // README: the trim alone left one end 0.150 s early (wheel 1).
  EXPECT_NEAR(t.slips[0].t_end_s - r.detectable_slips[0].t_end_s, -0.150, 0.01);
  // Every plant-level slip event is a detectable one: the detectable intervals start with them.
  ASSERT_EQ(r.slips.size(), 4u);
  for (size_t k = 0; k < 4; ++k) EXPECT_NEAR(r.detectable_slips[k].t_start_s, r.slips[k].t_start_s, 0.1);
}

// Slip-free driving: random moves on a grippy floor (the calibration scenario's mu 1.1,
// centred arm), servo targets through the true geometry (no over-constraint fight between the
// servos, the slip source of the nominal targets), 10+ minutes in all. A detected interval is
// false when no plant slip (|u| above the plant threshold, padded by one 0.1-s window) overlaps
// it. The design rate is one per hour; the README states none in 10.3 min, asserted here.
TEST(SlipSim, NoFalseIntervalInTenMinutesOfSlipFreeDriving) {
  double total_s = 0;
  size_t detected = 0, false_intervals = 0, plant_slips = 0, runs = 0;
  for (uint64_t seed = 1; total_s < 600.0; ++seed, ++runs) {
    sim::ScenarioConfig c = sim::makeScenario("random", seed);
    c.plant.friction.mu_static = 1.1;
    c.plant.friction.mu_kinetic = 1.0;
    c.plant.chassis.arm_com_body_m.setZero();
    c.servo.true_geometry_targets = true;
    const sim::SimResult r = sim::simulate(c);
    OdometryResult o;
    fusedOdometry(c.nominal, r.encoders, {}, o);
    for (const SlipInterval& s : o.slips) {
      const bool real = std::any_of(r.slips.begin(), r.slips.end(), [&](const sim::Interval& p) {
        return p.t_start_s - 0.1 < s.t_end_s && s.t_start_s < p.t_end_s + 0.1;
      });
      false_intervals += !real;
      std::printf("seed %llu: %s interval %.3f-%.3f wheel %d, peak %.3g rad\n", static_cast<unsigned long long>(seed),
                  real ? "plant-slip" : "FALSE", s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad);
    }
    detected += o.slips.size();
    plant_slips += r.slips.size();
    total_s += r.duration_s;
  }
  std::printf("%zu runs, %.1f min: %zu plant slip intervals, %zu detected, %zu false\n", runs, total_s / 60,
              plant_slips, detected, false_intervals);
  EXPECT_EQ(false_intervals, 0u);
  EXPECT_EQ(detected, 0u);
}

// Slip handling on the simulator's physics: the calibration scenario's four slip events,
// encoders only, nominal parameters, with the plant's geometry set to the nominal one so that
// the dead-reckoning error is the slip's (a radius error is calibration's job, no slip rule can
// remove it; printed too). Excluding the slipping wheel at least halves the max position error
// of plain least squares on seed 1 (on other seeds it does not:
// SlipSim.SlipHandlingOnThePhysicsSimulatorOverSixSeeds).
TEST(SlipSim, ExcludingTheSlippingWheelHalvesTheDeadReckoningError) {
  auto maxError = [](const sim::ScenarioConfig& c, const sim::SimResult& r, bool handle) {
    OdometryOptions opt;
    opt.slip.enabled = handle;
    OdometryResult o;
    fusedOdometry(c.nominal, r.encoders, opt, o);
    const data::Trajectory odo = anchorAt(o.trajectory, o.trajectory.t_s.front(), r.groundtruth.T_world_body.front());
    EXPECT_EQ(odo.size(), r.groundtruth.size());
    double e = 0;
    for (size_t k = 0; k < odo.size() && k < r.groundtruth.size(); ++k)
      e = std::max(e, std::hypot(odo.T_world_body[k].x - r.groundtruth.T_world_body[k].x,
                                 odo.T_world_body[k].y - r.groundtruth.T_world_body[k].y));
    return std::make_pair(e, o.slips.size());
  };
  sim::ScenarioConfig c = sim::makeScenario("calibration", 1);
  const sim::SimResult mismatched = sim::simulate(c);
  for (sim::WheelParams& w : c.plant.wheels) {
    w.radius_m = c.nominal.wheel_radius_m;
    w.toe_rad = 0.0;
  }
  c.plant.half_base_m = c.nominal.half_base_m;
  const sim::SimResult r = sim::simulate(c);
  const auto [plain, none] = maxError(c, r, false);
  const auto [handled, intervals] = maxError(c, r, true);
  const auto [plain_m, none_m] = maxError(c, mismatched, false);
  const auto [handled_m, intervals_m] = maxError(c, mismatched, true);
  std::printf("nominal geometry: plain %.3f mm, slip handled %.3f mm (%zu intervals; %zu plant slips, %zu "
              "detectable); true radii off nominal: plain %.2f mm, handled %.2f mm (%zu intervals)\n",
              plain * 1e3, handled * 1e3, intervals, r.slips.size(), r.detectable_slips.size(), plain_m * 1e3,
              handled_m * 1e3, intervals_m);
  EXPECT_EQ(none + none_m, 0u);
  EXPECT_EQ(intervals, r.detectable_slips.size());
  EXPECT_GE(intervals, 1u);
  EXPECT_GT(plain, 2e-4);  // the slips do move plain least squares off
  EXPECT_LE(handled, 0.5 * plain);
  EXPECT_LE(handled_m, plain_m);
}

// The same over seeds 1-6 of the calibration scenario (nominal geometry, so the error is the
// slip's), for the default posterior (smoothness alone) and the residual-shape slip models
// (SlipOptions::withSlipModels, fitted on the kinematic generator of tests/support/slip_sim.h):
// max position error of slip handling against plain least squares. The physics plant's slips
// are not one wheel's loss or burst alone (the servos fight; one wheel sheds the fight), and
// neither posterior is never worse here; the slip models lose more (docs/slip-real.md).
TEST(SlipSim, SlipHandlingOnThePhysicsSimulatorOverSixSeeds) {
  double sum[2] = {0, 0};
  size_t worse[2] = {0, 0};
  for (int seed = 1; seed <= 6; ++seed) {
    sim::ScenarioConfig c = sim::makeScenario("calibration", seed);
    for (sim::WheelParams& w : c.plant.wheels) {
      w.radius_m = c.nominal.wheel_radius_m;
      w.toe_rad = 0.0;
    }
    c.plant.half_base_m = c.nominal.half_base_m;
    const sim::SimResult r = sim::simulate(c);
    auto maxError = [&](const OdometryOptions& opt) {
      OdometryResult o;
      fusedOdometry(c.nominal, r.encoders, opt, o);
      const data::Trajectory odo = anchorAt(o.trajectory, o.trajectory.t_s.front(), r.groundtruth.T_world_body.front());
      double e = 0;
      for (size_t k = 0; k < odo.size() && k < r.groundtruth.size(); ++k)
        e = std::max(e, std::hypot(odo.T_world_body[k].x - r.groundtruth.T_world_body[k].x,
                                   odo.T_world_body[k].y - r.groundtruth.T_world_body[k].y));
      return e;
    };
    OdometryOptions plain, smooth, models;
    plain.slip.enabled = false;
    models.slip = SlipOptions::withSlipModels();
    const double e_plain = maxError(plain), e_smooth = maxError(smooth), e_models = maxError(models);
    std::printf("seed %d: plain %.3f mm, smoothness alone %.3f mm, slip models %.3f mm (%zu detectable slips)\n", seed,
                e_plain * 1e3, e_smooth * 1e3, e_models * 1e3, r.detectable_slips.size());
    sum[0] += e_smooth / e_plain / 6, sum[1] += e_models / e_plain / 6;
    worse[0] += e_smooth > e_plain, worse[1] += e_models > e_plain;
  }
  std::printf("mean ratio to plain: smoothness alone %.2f (worse on %zu of 6), slip models %.2f (worse on %zu)\n", sum[0],
              worse[0], sum[1], worse[1]);
  // Measured 2026-12-22: smoothness alone 0.26 / 2.01 / 2.21 / 1.67 / 0.32 / 0.45 of plain (mean
  // 1.15, worse on seeds 2-4); slip models 1.42 / 1.63 / 1.62 / 1.47 / 1.43 / 1.43 (mean 1.50,
  // worse on all six). Issue 20's "never worse" does not hold on this simulator.
  EXPECT_EQ(worse[0], 3u);
  EXPECT_NEAR(sum[0], 1.15, 0.15);
  EXPECT_EQ(worse[1], 6u);
  EXPECT_NEAR(sum[1], 1.50, 0.2);
  EXPECT_GT(sum[1], sum[0]);
}

}  // namespace
}  // namespace omniloc::odometry
