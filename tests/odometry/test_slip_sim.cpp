// Slip intervals on the simulator's physics (issue 3 acceptance): the `calibration` scenario's
// four slip events against truth.json's detectable slip intervals (sim/simulator.h,
// SlipTruthParams), and false intervals on slip-free simulated driving. Encoders only.

#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/sim/simulator.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "support/slip_sim.h"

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

// The calibration scenario with the plant's radii, toe and half base set to the nominal ones,
// so that the dead-reckoning error is the slip's.
sim::ScenarioConfig nominalGeometry(sim::ScenarioConfig c) {
  for (sim::WheelParams& w : c.plant.wheels) {
    w.radius_m = c.nominal.wheel_radius_m;
    w.toe_rad = 0.0;
  }
  c.plant.half_base_m = c.nominal.half_base_m;
  return c;
}

// Max position error of the encoder-only odometry of `opt` against r's ground truth (anchored at
// its first pose); the number of slip intervals in `slips`.
double maxSlipError(const sim::ScenarioConfig& c, const sim::SimResult& r, const OdometryOptions& opt,
                    size_t* slips = nullptr) {
  OdometryResult o;
  fusedOdometry(c.nominal, r.encoders, opt, o);
  const data::Trajectory odo = anchorAt(o.trajectory, o.trajectory.t_s.front(), r.groundtruth.T_world_body.front());
  EXPECT_EQ(odo.size(), r.groundtruth.size());
  double e = 0;
  for (size_t k = 0; k < odo.size() && k < r.groundtruth.size(); ++k)
    e = std::max(e, std::hypot(odo.T_world_body[k].x - r.groundtruth.T_world_body[k].x,
                               odo.T_world_body[k].y - r.groundtruth.T_world_body[k].y));
  if (slips) *slips = o.slips.size();
  return e;
}

// The plant slip that interval iv overlaps (the first), or nullptr.
const sim::Interval* overlappingSlip(const SlipInterval& iv, const sim::SimResult& r) {
  for (const sim::Interval& sl : r.detectable_slips)
    if (std::min(iv.t_end_s, sl.t_end_s) > std::max(iv.t_start_s, sl.t_start_s)) return &sl;
  return nullptr;
}

// `o` with truth's wheels: each interval's wheel that of the plant slip it overlaps (one-hot).
OdometryOptions withTruthWheels(OdometryOptions o, const sim::SimResult& r) {
  o.identify_slip_wheels = [&r](const DecodedEncoders&, std::vector<SlipInterval>& slips) {
    for (SlipInterval& iv : slips) {
      if (const sim::Interval* sl = overlappingSlip(iv, r)) iv.wheel = sl->index - 1;
      iv.wheel_probability.assign(4, 0.0);
      iv.wheel_probability[static_cast<size_t>(iv.wheel)] = 1.0;
      iv.confidence = 1.0;
    }
  };
  return o;
}

// The default noise model (automatic) keeps the nominal one on the physics simulator: its
// encoders are quantisation and radius errors within the tolerance, which the nominal model
// describes (SlipNoise.AutomaticKeepsTheNominalModelWhereItHolds: where it does not).
TEST(SlipSim, AutomaticNoiseIsNominalOnThePhysicsSimulator) {
  for (int seed = 1; seed <= 3; ++seed) {
    const sim::ScenarioConfig c = sim::makeScenario("calibration", static_cast<uint64_t>(seed));
    const SlipNoiseModel m = slipNoiseModel(decodeEncoders(sim::simulate(c).encoders, c.nominal), c.nominal);
    std::printf("seed %d: %s\n", seed, m.note.c_str());
    EXPECT_EQ(m.kind, SlipNoise::nominal);
    EXPECT_LT(m.nominal_alarm_ratio, 1.0);  // measured 0.06-0.55 on seeds 1-12 (2026-12-22)
    EXPECT_GT(m.nominal_alarm_ratio, 0.0);
  }
}

// Slip handling on the simulator's physics: the calibration scenario's four slip events,
// encoders only, nominal parameters, with the plant's geometry set to the nominal one so that
// the dead-reckoning error is the slip's (a radius error is calibration's job, no slip rule can
// remove it; printed too). Excluding the slipping wheel (truth's) at least halves the max
// position error of plain least squares on seed 1. The encoder history names the wrong wheel of
// this interval, at a confidence below the default gate, which keeps plain least squares there
// (seeds 1-6: SlipSim.SlipHandlingOnThePhysicsSimulatorOverSixSeeds).
TEST(SlipSim, ExcludingTheSlippingWheelHalvesTheDeadReckoningError) {
  OdometryOptions plain_opt, handled_opt;
  plain_opt.slip.enabled = false;
  handled_opt.exclude_min_confidence = 0.0;
  const sim::ScenarioConfig mismatched_c = sim::makeScenario("calibration", 1), c = nominalGeometry(mismatched_c);
  const sim::SimResult mismatched = sim::simulate(mismatched_c), r = sim::simulate(c);
  size_t none = 0, intervals = 0, none_m = 0, intervals_m = 0;
  const double plain = maxSlipError(c, r, plain_opt, &none), handled = maxSlipError(c, r, handled_opt, &intervals);
  const double plain_m = maxSlipError(c, mismatched, plain_opt, &none_m),
               handled_m = maxSlipError(c, mismatched, handled_opt, &intervals_m);
  std::printf("nominal geometry: plain %.3f mm, slip handled %.3f mm (%zu intervals; %zu plant slips, %zu "
              "detectable); true radii off nominal: plain %.2f mm, handled %.2f mm (%zu intervals)\n",
              plain * 1e3, handled * 1e3, intervals, r.slips.size(), r.detectable_slips.size(), plain_m * 1e3,
              handled_m * 1e3, intervals_m);
  EXPECT_EQ(none + none_m, 0u);
  EXPECT_EQ(intervals, r.detectable_slips.size());
  EXPECT_GE(intervals, 1u);
  EXPECT_GT(plain, 2e-4);  // the slips do move plain least squares off
  const double truth_wheel = maxSlipError(c, r, withTruthWheels(handled_opt, r)), gated = maxSlipError(c, r, {});
  std::printf("truth's wheel excluded %.3f mm, the default gate %.3f mm\n", truth_wheel * 1e3, gated * 1e3);
  // Measured 2026-12-22: plain 0.894 mm, truth's wheel 0.233 mm (0.26x), the named wheel 1.774 mm
  // (1.98x: wrong since the smoothness evidence is binned at 10 ms; right before, on 5 ms rates),
  // the default gate 0.894 mm; true radii: plain 24.51 mm, handled 23.13 mm.
  EXPECT_LE(truth_wheel, 0.5 * plain);
  EXPECT_NEAR(handled / plain, 1.98, 0.3);
  EXPECT_LE(gated, plain * (1 + 1e-9));
  EXPECT_LE(handled_m, plain_m);
}

// The same over seeds 1-6 of the calibration scenario (nominal geometry, so the error is the
// slip's): max position error of slip handling against plain least squares with every interval
// re-fitted (no confidence gate), for the named wheel (smoothness alone), the posterior-mean
// re-fit, the learned noise model (named and mean), and the residual-shape slip models
// (SlipOptions::withSlipModels, fitted on the kinematic generator of tests/support/slip_sim.h),
// and for confidence gates 0.5-0.9. The physics plant's slips are not one wheel's loss or burst
// alone (the servos fight; one wheel sheds the fight), and no ungated variant is never worse here
// (docs/slip-real.md); the default gate is chosen in SlipSim.ExclusionGateChosenOnBothGenerators.
TEST(SlipSim, SlipHandlingOnThePhysicsSimulatorOverSixSeeds) {
  OdometryOptions plain, named, mean;
  plain.slip.enabled = false;
  named.exclude_min_confidence = mean.exclude_min_confidence = 0.0;
  mean.slip_refit = OdometryOptions::SlipRefit::kPosteriorMean;
  std::vector<std::pair<std::string, OdometryOptions>> variants = {
      {"named, every interval", named}, {"posterior mean", mean}, {"gate 0.9", named},
      {"learned, named", named},        {"learned, mean", mean},  {"slip models", named}};
  variants[2].second.exclude_min_confidence = 0.9;
  variants[3].second.slip.noise = variants[4].second.slip.noise = SlipNoise::learned;
  variants[5].second.slip = SlipOptions::withSlipModels();
  variants.emplace_back("default (gate 0.7)", OdometryOptions{});
  variants.emplace_back("inertia, every interval", named);
  variants.back().second.slip = SlipOptions::withInertia();
  variants.emplace_back("inertia, default gate", OdometryOptions{});
  variants.back().second.slip = SlipOptions::withInertia();
  variants.emplace_back("inertia, mean", mean);
  variants.back().second.slip = SlipOptions::withInertia();
  for (double gate : {0.5, 0.6, 0.7, 0.8})  // confidence gates below 0.9, on both re-fits
    for (const auto& [label, opt] : {std::pair{"named", named}, std::pair{"mean", mean}}) {
      variants.emplace_back(fmt::format("{}, gate {:.1f}", label, gate), opt);
      variants.back().second.exclude_min_confidence = gate;
    }
  std::vector<double> sum(variants.size(), 0.0), worst(variants.size(), 0.0);
  std::vector<size_t> worse(variants.size(), 0);
  double oracle_sum = 0, oracle_worst = 0, confidence = 0;
  size_t named_intervals = 0, named_right = 0;
  for (int seed = 1; seed <= 6; ++seed) {
    const sim::ScenarioConfig c = nominalGeometry(sim::makeScenario("calibration", seed));
    const sim::SimResult r = sim::simulate(c);
    const double e_plain = maxSlipError(c, r, plain);
    std::printf("seed %d (%zu detectable slips): plain %.3f mm; ratios", seed, r.detectable_slips.size(), e_plain * 1e3);
    for (size_t v = 0; v < variants.size(); ++v) {
      const double ratio = maxSlipError(c, r, variants[v].second) / e_plain;
      std::printf(" %.2f", ratio);
      sum[v] += ratio / 6, worse[v] += ratio > 1, worst[v] = std::max(worst[v], ratio);
    }
    const OdometryOptions oracle = withTruthWheels(named, r);  // the plant slip each interval overlaps
    {  // the encoder history's names against truth's
      OdometryResult o;
      fusedOdometry(c.nominal, r.encoders, named, o);
      for (const SlipInterval& iv : o.slips)
        if (const sim::Interval* sl = overlappingSlip(iv, r))
          ++named_intervals, named_right += iv.wheel == sl->index - 1, confidence += iv.confidence;
    }
    const double ratio = maxSlipError(c, r, oracle) / e_plain;
    std::printf("; true wheels %.2f\n", ratio);
    oracle_sum += ratio / 6, oracle_worst = std::max(oracle_worst, ratio);
  }
  std::printf("true wheels: mean ratio to plain %.2f, worst %.2f; the history named %zu of %zu right (mean confidence "
              "%.2f)\n",
              oracle_sum, oracle_worst, named_right, named_intervals, confidence / static_cast<double>(named_intervals));
  for (size_t v = 0; v < variants.size(); ++v)
    std::printf("%-20s mean ratio to plain %.2f, worst %.2f, worse on %zu of 6\n", variants[v].first.c_str(), sum[v],
                worst[v], worse[v]);
  // Measured 2026-12-22 (smoothness rates binned at 10 ms), ratios for seeds 1-6:
  //   default (gate 0.7) 1.00 0.30 1.00 1.00 1.00 1.00 (mean 0.88, never worse)
  //   inertia variants: below
  //   named, every interval 1.98 0.49 2.03 0.40 1.04 0.45 (mean 1.07, worse on 3)
  //   posterior mean  1.06 0.30 1.39 0.74 0.79 0.39 (0.78, 2)
  //   gate 0.9        1.00 0.59 1.00 1.00 1.00 1.00 (0.93, never worse)
  //   learned, named  2.11 0.46 1.87 1.50 0.16 0.15 (1.04, 3)
  //   learned, mean   1.63 0.38 1.30 0.83 0.77 0.30 (0.87, 2)
  //   slip models     1.39 0.49 1.34 0.85 1.28 0.45 (0.97, 3)
  //   gates 0.5 / 0.6 / 0.7 / 0.8, named: mean 0.87 / 0.83 / 0.88 / 0.93, worse on 1 / 1 / 0 / 0;
  //   with the mean: 0.79 / 0.79 / 0.88 / 0.93, worse on 1 / 1 / 0 / 0
  //   true wheels     0.26 0.14 0.70 0.40 0.19 0.45 (0.36, never worse): the exclusion is right,
  //                   the names less so: 10 of 16 right at a mean confidence of 0.50
  // Per-increment evidence (before the 10 ms bins; the plant logs at 200 Hz): named 1.15, worse
  // on 3; posterior mean 0.91, 2; slip models 1.43, 6; 7 of 16 named right; gate 0.75 1.00.
  EXPECT_EQ(worse[0], 3u);
  EXPECT_NEAR(sum[0], 1.07, 0.15);
  EXPECT_EQ(worse[1], 2u);
  EXPECT_NEAR(sum[1], 0.78, 0.12);
  EXPECT_LT(worst[1], worst[0]);
  EXPECT_EQ(worse[5], 3u);
  EXPECT_NEAR(sum[5], 0.97, 0.15);
  EXPECT_LT(oracle_worst, 0.85);
  EXPECT_EQ(named_intervals, 16u);
  EXPECT_GE(named_right, 9u);
  EXPECT_LE(named_right, 11u);
  EXPECT_LT(oracle_sum, 0.45);
  EXPECT_LE(worst[6], 1.0 + 1e-9);
  EXPECT_NEAR(sum[6], 0.88, 0.08);
  // The inertia evidence (fitted on seeds 101-120, SlipSim.InertiaEvidenceFittedOnOtherPhysicsSeeds):
  // every interval 0.26 0.39 1.29 0.40 0.19 0.45 (0.50, worse on 1); default gate 0.26 0.30 1.29
  // 0.40 0.19 0.45 (0.48, 1); posterior mean 0.24 0.20 1.12 0.38 0.16 0.43 (0.42, 1; truth's
  // wheels 0.36). Per-increment (before the bins): 0.52, 1; 0.44, never worse; 0.37, never.
  EXPECT_LE(worse[8], 1u);
  EXPECT_LT(sum[8], 0.55);
  EXPECT_LE(worse[9], 1u);
  EXPECT_LT(sum[9], 0.48);
}

// The default confidence gate (OdometryOptions::exclude_min_confidence), chosen on two
// generators: of the gates 0-0.9, those never worse than plain least squares (to rounding) on
// the physics simulator's seeds 1-6 (nominal geometry), and of them the lowest mean ratio on the
// kinematic generator's training seeds 120-399 (tests/support/slip_sim.h, radii 1.5 % off; the
// attribution benchmark's). Held out: physics seeds 7-12 and the benchmark's seeds 100-119.
TEST(SlipSim, ExclusionGateChosenOnBothGenerators) {
  const std::vector<double> gates = {0.0, 0.5, 0.6, 0.7, 0.75, 0.8, 0.85, 0.9};
  const size_t G = gates.size();
  std::vector<test::Score> phys_train(G), phys_held(G), kin_train(G), kin_held(G);
  for (auto* v : {&phys_train, &phys_held})
    for (test::Score& s : *v) s.tolerance = 1e-9;
  auto gated = [&](size_t g) {
    OdometryOptions o;
    o.exclude_min_confidence = gates[g];
    return o;
  };
  for (int seed = 1; seed <= 12; ++seed) {
    const sim::ScenarioConfig c = nominalGeometry(sim::makeScenario("calibration", seed));
    const sim::SimResult r = sim::simulate(c);
    OdometryOptions plain;
    plain.slip.enabled = false;
    const double e_plain = maxSlipError(c, r, plain);
    for (size_t g = 0; g < G; ++g) (seed <= 6 ? phys_train : phys_held)[g].add(maxSlipError(c, r, gated(g)) / e_plain);
  }
  const data::Platform p = test::simPlatform();
  for (unsigned seed = 100; seed < 400; ++seed) {
    std::vector<test::SlipEvent> truth;
    const test::SimLog sim = test::benchmarkLog(p, seed, truth);
    const double e_plain = test::plainMaxError(p, sim);
    for (size_t g = 0; g < G; ++g) {
      OdometryOptions o = gated(g);
      o.covariance = false;
      (seed < 120 ? kin_held : kin_train)[g].add(test::maxPositionError(sim.truth, robustOdometry(p, sim.log, o).trajectory) / e_plain);
    }
  }
  size_t chosen = G;
  std::printf("gate | physics 1-6: mean worst worse | kinematic 120-399 | held out: physics 7-12 | kinematic 100-119\n");
  for (size_t g = 0; g < G; ++g) {
    auto f = [](const test::Score& s) { return fmt::format("{:.3f} {:.3f} {:3d}", s.mean(), s.worst, s.worse); };
    std::printf("%.2f | %s | %s | %s | %s\n", gates[g], f(phys_train[g]).c_str(), f(kin_train[g]).c_str(),
                f(phys_held[g]).c_str(), f(kin_held[g]).c_str());
    if (phys_train[g].worse == 0 && (chosen == G || kin_train[g].mean() < kin_train[chosen].mean())) chosen = g;
  }
  ASSERT_LT(chosen, G);
  std::printf("chosen gate %.2f\n", gates[chosen]);
  // Measured 2026-12-22 (physics 1-6 | kinematic 120-399 | physics 7-12 | kinematic 100-119):
  //   0     1.065 2.025 3 | 0.277 1.597 9 | 0.939 1.734 2 | 0.285 0.986 0
  //   0.6   0.830 1.230 1 | 0.276 1.597 6 | 0.800 1.062 1 | 0.292 0.986 0
  //   0.7   0.884 1.000 0 | 0.276 1.597 7 | 0.791 1.062 1 | 0.292 0.986 0   (chosen)
  //   0.75  0.932 1.000 0 | 0.283 1.775 8 | 0.791 1.062 1 | 0.291 0.986 0
  //   0.9   0.932 1.000 0 | 0.297 1.775 9 | 0.949 1.062 1 | 0.295 0.986 0
  // Before the smoothness rates were binned at 10 ms (the plant logs at 200 Hz) the rule chose
  // 0.75: physics 1-6 1.000, held out 0.896, never worse. Now every gate from 0.6 up is worse
  // than plain on one held-out physics seed (1.062).
  EXPECT_EQ(gates[chosen], OdometryOptions{}.exclude_min_confidence);
  EXPECT_LE(phys_held[chosen].worse, 1u);
  EXPECT_LT(phys_held[chosen].worst, 1.1);
  EXPECT_NEAR(phys_held[chosen].mean(), 0.791, 0.06);
  EXPECT_EQ(kin_held[chosen].worse, 0u);
  EXPECT_LT(kin_held[chosen].mean(), 0.33);
  EXPECT_GT(phys_train[0].worst, 1.8);  // ungated, a wrong name doubles the error
}

// Physics events: the detected intervals of the calibration scenario on seeds [from, to), with
// the plant's geometry and with nominal geometry, each with the wheel of the plant slip it
// overlaps (intervals overlapping none are left out); encoders logged at rate_hz (the
// scenario's 200 Hz by default), the evidence in bins of bin_s.
std::vector<std::pair<SlipInterval, int>> physicsEvents(int from, int to, double rate_hz = 0, double bin_s = 0.01) {
  std::vector<std::pair<SlipInterval, int>> events;
  OdometryOptions opt;
  opt.slip.attribution_bin_s = bin_s;
  for (int seed = from; seed < to; ++seed)
    for (bool nominal : {false, true}) {
      const sim::ScenarioConfig c0 = sim::makeScenario("calibration", seed);
      sim::ScenarioConfig c = nominal ? nominalGeometry(c0) : c0;
      if (rate_hz > 0) c.encoders.rate_hz = rate_hz;
      const sim::SimResult r = sim::simulate(c);
      OdometryResult o;
      fusedOdometry(c.nominal, r.encoders, opt, o);
      for (const SlipInterval& iv : o.slips)
        if (const sim::Interval* sl = overlappingSlip(iv, r)) events.emplace_back(iv, sl->index - 1);
    }
  return events;
}

// Names right, wrong above 0.9, mean NLL of the true wheel and expected calibration error of
// the posterior `so` over events.
struct Attribution {
  size_t events = 0, right = 0, sure_wrong = 0;
  double nll = 0, ece = 0;
};
Attribution attribution(std::vector<std::pair<SlipInterval, int>>& events, const SlipOptions& so) {
  Attribution a;
  a.events = events.size();
  std::vector<test::Outcome> out;
  for (auto& [iv, truth] : events) {
    wheelPosterior(so, iv);
    a.nll -= std::log(std::max(iv.wheel_probability[static_cast<size_t>(truth)], 1e-300)) / static_cast<double>(a.events);
    out.push_back({iv.confidence, iv.wheel == truth});
  }
  const test::Reliability r = test::reliability(out, false);
  a.right = r.right, a.sure_wrong = r.sure_wrong, a.ece = r.ece;
  return a;
}

// The inertia evidence (slip.h): a wheel that lost traction does not follow the body's
// acceleration. SlipOptions::withInertia is the fit (tau, gamma, rho by the mean NLL of the true
// wheel) on physics seeds 101-120, with and without the plant's radius errors; held out are
// seeds 1-12 of the same plant, and the kinematic benchmark's seeds 100-119, whose spins and
// skids do not follow the body's acceleration: there it names the wheel at chance, confidently.
TEST(SlipSim, InertiaEvidenceFittedOnOtherPhysicsSeeds) {
  auto train = physicsEvents(101, 121), held = physicsEvents(1, 13);
  auto kinematic = test::benchmarkEvents(test::simPlatform(), 100, 120);
  SlipOptions fit;
  double best_nll = std::numeric_limits<double>::infinity();
  for (double rho : {0.8, 0.9, 1.0})
    for (double tau : {0.02, 0.05, 0.1, 0.2, 0.39})
      for (double gamma : {1.0, 2.0, 3.0, 4.0, 6.0, 8.0}) {
        SlipOptions so;
        so.attribution_temperature = tau, so.inertia_weight = gamma, so.inertia_prior = rho;
        if (const double nll = attribution(train, so).nll; nll < best_nll) best_nll = nll, fit = so;
      }
  std::printf("fit on %zu physics events: tau %.2f, gamma %.1f, rho %.2f, NLL %.4f\n", train.size(),
              fit.attribution_temperature, fit.inertia_weight, fit.inertia_prior, best_nll);
  Attribution a[2][3];  // default, inertia x physics held out, kinematic held out, physics training
  for (int v = 0; v < 2; ++v) {
    const SlipOptions so = v ? SlipOptions::withInertia() : SlipOptions{};
    a[v][0] = attribution(held, so), a[v][1] = attribution(kinematic, so), a[v][2] = attribution(train, so);
    for (int s = 0; s < 3; ++s)
      std::printf("%s, %s: %zu events, right %zu, NLL %.4f, ECE %.3f, wrong above 0.9: %zu\n",
                  v ? "inertia" : "default", s == 0 ? "physics 1-12" : s == 1 ? "kinematic 100-119" : "physics 101-120",
                  a[v][s].events, a[v][s].right, a[v][s].nll, a[v][s].ece, a[v][s].sure_wrong);
  }
  // Measured 2026-12-22 (evidence in 10 ms bins): fit tau 0.1, gamma 6, rho 0.9 (NLL 0.2900;
  // default 0.6728). Held out, physics 1-12: right 74 of 83 (default 62), NLL 0.2815 (0.7566),
  // ECE 0.062 (0.097), one wrong above 0.9 (0); kinematic 100-119: right 50 of 72 (66), ECE
  // 0.214, 7 wrong above 0.9 (0). On per-increment evidence (the plant's 5 ms) the fit was tau
  // 0.02, gamma 4, rho 1: physics 76, ECE 0.032, none; kinematic 27, 31 wrong above 0.9; and at
  // a 1 kHz log it named 4 of 83 physics intervals right (binned: 72).
  EXPECT_GE(a[1][0].right, 70u);
  EXPECT_LE(a[0][0].right, 67u);
  EXPECT_LT(a[1][0].nll, 0.33);
  EXPECT_LT(a[1][0].ece, 0.075);
  EXPECT_LE(a[1][0].sure_wrong, 1u);
  EXPECT_LE(a[1][1].right, 58u);  // out of its model: not the default
  EXPECT_GE(a[1][1].sure_wrong, 4u);
  EXPECT_EQ(fit.attribution_temperature, SlipOptions::withInertia().attribution_temperature);
  EXPECT_EQ(fit.inertia_weight, SlipOptions::withInertia().inertia_weight);
  EXPECT_EQ(fit.inertia_prior, SlipOptions::withInertia().inertia_prior);
}


// The logging rate: the held-out physics seeds 1-12 logged at 1 kHz instead of 200 Hz. The
// evidence in 10 ms bins (SlipOptions::attribution_bin_s) names the wheels about as at 200 Hz;
// per increment the inertia evidence (fitted at 200 Hz) names almost none right.
TEST(SlipSim, EvidenceDoesNotSharpenWithTheLoggingRate) {
  auto fast = physicsEvents(1, 13, 1000), raw = physicsEvents(1, 13, 1000, 0.0);
  const Attribution s = attribution(fast, SlipOptions{}), in = attribution(fast, SlipOptions::withInertia());
  const Attribution raw_in = attribution(raw, SlipOptions::withInertia());
  std::printf("1 kHz, 10 ms bins: %zu events; smoothness right %zu (ECE %.3f, %zu wrong above 0.9), inertia right %zu "
              "(ECE %.3f, %zu); per increment, inertia right %zu of %zu (ECE %.3f, %zu)\n",
              s.events, s.right, s.ece, s.sure_wrong, in.right, in.ece, in.sure_wrong, raw_in.right, raw_in.events,
              raw_in.ece, raw_in.sure_wrong);
  // Measured 2026-12-22: 83 events; smoothness 66 (ECE 0.159, none), inertia 72 (0.090, none);
  // per increment inertia 14 of 83 (0.431, 2; with the per-increment fit tau 0.02, gamma 4,
  // rho 1: 4 of 83). At 200 Hz: smoothness 62, inertia 74.
  EXPECT_EQ(s.events, 83u);
  EXPECT_GE(s.right, 60u);
  EXPECT_GE(in.right, 66u);
  EXPECT_LE(in.sure_wrong, 1u);
  EXPECT_LE(raw_in.right, 25u);
}

// Choosing the evidence from the recording itself (smoothness or inertia, issue 20), measured and
// not built. Per interval a_i = -sqrt(M) c_i (the inertia evidence's argument, slip.h). Fitted on
// training recordings, Gaussians: the physics plant's slipping wheel, its other wheels, and the
// kinematic generator's wheels (any). A recording's log Bayes factor "traction losses" against
// "slips of any timing" sums over its intervals log((1/4) sum_w f1(a_w) prod_(i != w) f0(a_i)) -
// sum_i log fk(a_i); above 0: inertia. Held out: physics seeds 1-12 (both geometries) and the
// benchmark's seeds 100-119.
TEST(SlipSim, AttributionEvidenceChosenPerRecordingFailsTheBenchmark) {
  struct Recording {
    bool physics = false, training = false;
    std::vector<SlipInterval> intervals;
    std::vector<std::pair<SlipInterval, int>> events;
  };
  std::vector<Recording> recs;
  for (int seed = 1; seed <= 130; ++seed) {
    if (seed > 12 && seed <= 100) continue;
    for (bool nominal : {false, true}) {
      const sim::ScenarioConfig c0 = sim::makeScenario("calibration", static_cast<uint64_t>(seed)),
                                c = nominal ? nominalGeometry(c0) : c0;
      const sim::SimResult r = sim::simulate(c);
      OdometryResult o;
      fusedOdometry(c.nominal, r.encoders, OdometryOptions{}, o);
      Recording rec{true, seed > 100, o.slips, {}};
      for (const SlipInterval& iv : o.slips)
        if (const sim::Interval* sl = overlappingSlip(iv, r)) rec.events.emplace_back(iv, sl->index - 1);
      recs.push_back(std::move(rec));
    }
  }
  const data::Platform p = test::simPlatform();
  for (unsigned seed = 100; seed < 400; ++seed) {
    const test::BenchmarkRun b = test::benchmarkRun(p, seed);
    Recording rec{false, seed >= 120, b.result.slips, {}};
    for (const test::SlipEvent& e : b.truth)
      if (const SlipInterval* iv = test::matchingInterval(b.result.slips, e)) rec.events.emplace_back(*iv, e.wheel);
    recs.push_back(std::move(rec));
  }
  auto arg = [](const SlipInterval& iv, int i) {
    return -std::sqrt(iv.residual_samples) * iv.inertia_corr[static_cast<size_t>(i)];
  };
  struct Gauss {
    double n = 0, s = 0, ss = 0;
    void add(double x) { n += 1, s += x, ss += x * x; }
    double mean() const { return s / n; }
    double sd() const { return std::sqrt(ss / n - mean() * mean()); }
    double logpdf(double x) const { return -0.5 * std::pow((x - mean()) / sd(), 2) - std::log(sd()); }
  } slipping, others, kinematic;
  for (const Recording& rec : recs) {
    if (!rec.training) continue;
    if (!rec.physics)
      for (const SlipInterval& iv : rec.intervals)
        for (int i = 0; i < 4; ++i) kinematic.add(arg(iv, i));
    else
      for (const auto& [iv, w] : rec.events)
        for (int i = 0; i < 4; ++i) (i == w ? slipping : others).add(arg(iv, i));
  }
  auto bayesFactor = [&](const Recording& rec) {
    double B = 0;
    for (const SlipInterval& iv : rec.intervals) {
      double l[4], top = -std::numeric_limits<double>::infinity(), z = 0;
      for (int w = 0; w < 4; ++w) {
        l[w] = 0;
        for (int i = 0; i < 4; ++i) l[w] += (i == w ? slipping : others).logpdf(arg(iv, i));
        top = std::max(top, l[w]);
      }
      for (double x : l) z += std::exp(x - top);
      B += top + std::log(z / 4);
      for (int i = 0; i < 4; ++i) B -= kinematic.logpdf(arg(iv, i));
    }
    return B;
  };
  std::printf("fitted a: slipping wheel %.2f +- %.2f, its others %.2f +- %.2f (physics); kinematic %.2f +- %.2f\n",
              slipping.mean(), slipping.sd(), others.mean(), others.sd(), kinematic.mean(), kinematic.sd());
  // [physics, kinematic] x [training, held out]: recordings, of them inertia chosen; held-out
  // events under the per-recording choice.
  size_t n[2][2] = {{0, 0}, {0, 0}}, inertia[2][2] = {{0, 0}, {0, 0}};
  std::vector<std::pair<SlipInterval, int>> chosen[2], smooth[2];
  for (Recording& rec : recs) {
    const int g = rec.physics ? 0 : 1, t = rec.training ? 0 : 1;
    const bool use_inertia = bayesFactor(rec) > 0;
    ++n[g][t];
    inertia[g][t] += use_inertia;
    if (rec.training) continue;
    for (auto& [iv, w] : rec.events) {
      SlipInterval x = iv;
      wheelPosterior(use_inertia ? SlipOptions::withInertia() : SlipOptions{}, x);
      chosen[g].emplace_back(x, w);
      smooth[g].emplace_back(iv, w);
    }
  }
  for (int g = 0; g < 2; ++g)
    std::printf("%s: inertia chosen on %zu of %zu training recordings, %zu of %zu held out\n",
                g ? "kinematic" : "physics", inertia[g][0], n[g][0], inertia[g][1], n[g][1]);
  // Held out, per-recording choice against smoothness alone (the default).
  test::Reliability r[2][2];
  for (int g = 0; g < 2; ++g)
    for (int v = 0; v < 2; ++v) {
      std::vector<test::Outcome> out;
      for (auto [iv, w] : v ? smooth[g] : chosen[g]) {
        if (v) wheelPosterior(SlipOptions{}, iv);
        out.push_back({iv.confidence, iv.wheel == w});
      }
      r[g][v] = test::reliability(out, false);
      std::printf("%s held out, %s: %zu events, right %zu, ECE %.3f, wrong above 0.9: %zu\n", g ? "kinematic" : "physics",
                  v ? "smoothness alone" : "chosen per recording", out.size(), r[g][v].right, r[g][v].ece,
                  r[g][v].sure_wrong);
    }
  // Measured 2026-12-22 (evidence in 10 ms bins): a fits 0.89 +- 0.57 (slipping), -0.37 +- 0.78
  // (others), 0.44 +- 2.07 (kinematic). Inertia chosen on 59 of 60 / 24 of 24 physics
  // recordings, 38 of 280 / 3 of 20 kinematic ones. Held out: physics 74 of 83 right, ECE 0.062,
  // one wrong above 0.9 (smoothness 62, 0.097, none); kinematic 64 of 72, ECE 0.054, one wrong
  // above 0.9 (smoothness 66, 0.026, none). The kinematic benchmark's acceptance (ECE at most
  // 0.05, none wrong above 0.9) fails, narrowly, so not built. (On per-increment evidence:
  // 20 of 24 / 6 of 20 chosen; kinematic 58 of 72, ECE 0.123, 7 wrong above 0.9.)
  EXPECT_GE(inertia[0][1], 21u);
  EXPECT_GE(inertia[1][0], 25u);
  EXPECT_GE(inertia[1][1], 2u);
  EXPECT_GE(r[0][0].right, 68u);
  EXPECT_LE(r[0][0].right, 78u);
  EXPECT_GT(r[1][0].ece, 0.04);
  EXPECT_GE(r[1][0].sure_wrong, 1u);
  EXPECT_LT(r[1][1].ece, 0.035);
}

}  // namespace
}  // namespace omniloc::odometry
