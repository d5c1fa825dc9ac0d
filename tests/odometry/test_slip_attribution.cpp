// Slip attribution without video on simulated encoder logs (tests/support/slip_sim.h): many
// spins, skids and creeps on every wheel, speeds drawn at random, radii 1.5 % off nominal.
// Measures how well `confidence` (slip.h: leave-one-out roughness of the encoder history,
// tempered by SlipOptions::attribution_temperature) is calibrated (reliability table, expected
// calibration error) and what excluding the named wheel does to the dead reckoning against plain
// least squares, on seeds 100-119; the temperature is fitted on seeds 120-399 (held out from the
// figures; docs/slip-real.md).

#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

using test::maxPositionError;
using test::Outcome;
using test::reliability;
using test::Reliability;
using test::Score;

// A 60 s log at the generator's default speeds, radii 1.5 % off, the four events of test::drawEvents(seed).
test::SimLog fourEventLog(const data::Platform& p, unsigned seed) {
  std::mt19937 rng(seed);
  test::SimOptions o;
  o.seed = seed;
  o.radius_sigma = 0.015;
  o.slips = test::drawEvents(rng);
  return test::simulate(p, o);
}

// The detected interval matching each event of the training seeds 120-399, with its true wheel.
std::vector<std::pair<SlipInterval, int>> trainingEvents(const data::Platform& p) { return test::benchmarkEvents(p, 120, 400); }

// Mean negative log-likelihood of the true wheel under the posterior of `so` (slip.h); the
// evidence in each SlipInterval does not depend on so.
double meanNll(std::vector<std::pair<SlipInterval, int>>& events, const SlipOptions& so) {
  double sum = 0;
  for (auto& [iv, truth] : events) {
    wheelPosterior(so, iv);
    sum -= std::log(std::max(iv.wheel_probability[static_cast<size_t>(truth)], 1e-300));
  }
  return sum / static_cast<double>(events.size());
}

// The default temperature is what the fit on other seeds gives: tau minimising the negative
// log-likelihood of the true wheel, sum -log softmax(tau L)_true, over the events of seeds
// 120-399 (smoothness alone; L = wheel_log_likelihood, which does not depend on tau).
TEST(SlipAttribution, TemperatureFittedOnOtherSeedsIsTheDefault) {
  std::vector<std::pair<SlipInterval, int>> events = trainingEvents(test::simPlatform());
  SlipOptions so;  // beta = 0: smoothness alone
  double best_tau = 0, best_nll = std::numeric_limits<double>::infinity();
  for (int k = 10; k <= 100; ++k) {
    so.attribution_temperature = k / 100.0;
    const double nll = meanNll(events, so);
    if (nll < best_nll) best_nll = nll, best_tau = so.attribution_temperature;
  }
  std::printf("%zu events in 280 logs: tau %.2f, mean NLL %.4f\n", events.size(), best_tau, best_nll);
  // Measured 2026-12-18 with the nominal noise model: 987 events, tau 0.39, mean NLL 0.1787
  // (5-fold choices 0.37-0.41). 2026-12-22, with the automatic model (the default; learned on 25
  // of the 280 logs, where the nominal test raised 7 false intervals each): 997 events, tau
  // 0.38, NLL 0.1875; the default stays 0.39, one grid step off.
  EXPECT_EQ(events.size(), 997u);
  EXPECT_NEAR(best_tau, SlipOptions{}.attribution_temperature, 0.015);
}

// The residual-shape slip models (slip.h, SlipOptions::withSlipModels): tau, beta and pi fitted
// like tau alone, by the NLL of the true wheel over the events of seeds 120-399 on a grid; then,
// on the held-out seeds 100-119, their names, calibration and exclusion against the default
// (smoothness alone). They are not the default: on the physics simulator they lose
// (SlipSim.SlipHandlingOnThePhysicsSimulatorOverSixSeeds).
TEST(SlipAttribution, SlipModelsFittedOnOtherSeedsAndHeldOut) {
  const data::Platform p = test::simPlatform();
  std::vector<std::pair<SlipInterval, int>> events = trainingEvents(p);
  auto nll = [&](const SlipOptions& so) { return meanNll(events, so); };
  SlipOptions best, so;
  double best_nll = std::numeric_limits<double>::infinity();
  for (int k = 20; k <= 80; k += 2)
    for (double beta : {0.01, 0.015, 0.02, 0.025, 0.03, 0.035, 0.04, 0.05, 0.06, 0.08})
      for (double pi : {0.5, 0.7, 0.8, 0.9, 0.95, 0.97, 0.99, 0.995, 0.999}) {
        so.attribution_temperature = k / 100.0, so.shape_temperature = beta, so.loss_prior = pi;
        const double v = nll(so);
        if (v < best_nll) best_nll = v, best = so;
      }
  const double nll_default = nll(SlipOptions{});
  std::printf("%zu events in 280 logs: tau %.2f, beta %.3f, pi %.2f, mean NLL %.4f (smoothness alone: %.4f)\n",
              events.size(), best.attribution_temperature, best.shape_temperature, best.loss_prior, best_nll,
              nll_default);
  const SlipOptions models = SlipOptions::withSlipModels();
  EXPECT_NEAR(best.attribution_temperature, models.attribution_temperature, 0.011);
  EXPECT_NEAR(best.shape_temperature, models.shape_temperature, 0.001);
  EXPECT_NEAR(best.loss_prior, models.loss_prior, 0.001);
  // Held out: seeds 100-119, both posteriors.
  struct Held {
    std::vector<Outcome> out;
    Score ratio;
  } held[2];
  for (unsigned seed = 100; seed < 120; ++seed) {
    std::vector<test::SlipEvent> truth;
    const test::SimLog sim = test::benchmarkLog(p, seed, truth);
    const double e_plain = test::plainMaxError(p, sim);
    for (int m = 0; m < 2; ++m) {
      OdometryOptions o;
      o.covariance = false;
      if (m) o.slip = models;
      const OdometryResult r = robustOdometry(p, sim.log, o);
      const double ratio = maxPositionError(sim.truth, r.trajectory) / e_plain;
      held[m].ratio.add(ratio);
      for (const test::SlipEvent& e : truth)
        if (const SlipInterval* iv = test::matchingInterval(r.slips, e)) held[m].out.push_back({iv->confidence, iv->wheel == e.wheel});
    }
  }
  Reliability rel[2];
  for (int m = 0; m < 2; ++m) {
    rel[m] = reliability(held[m].out, false);
    std::printf("held out, %s: %zu detected, right %zu, ECE %.3f, wrong above 0.9: %zu; robust / plain %.3f, worse on "
                "%zu of 20\n",
                m ? "slip models" : "smoothness alone", held[m].out.size(), rel[m].right, rel[m].ece, rel[m].sure_wrong,
                held[m].ratio.mean(), held[m].ratio.worse);
  }
  reliability(held[1].out, true);  // the slip models' table
  // Measured 2026-12-22 with the automatic noise model: fit tau 0.72, beta 0.05, pi 0.99, NLL
  // 0.0494 (smoothness alone 0.1875; with the nominal model the fit was 0.62, 0.035, 0.97).
  // Held out: right 69 of 72 (66), ECE 0.042 (0.026), none wrong above 0.9 (none), robust /
  // plain 0.299 (0.292) at the default gate 0.7, never worse (never).
  EXPECT_LT(best_nll, 0.062);
  EXPECT_GT(nll_default, 3.0 * best_nll);
  EXPECT_GE(rel[1].right, rel[0].right + 2);
  EXPECT_LT(rel[1].ece, 0.053);
  EXPECT_EQ(rel[1].sure_wrong, 0u);
  EXPECT_LT(held[1].ratio.mean(), 0.36);
  EXPECT_EQ(held[1].ratio.worse, 0u);
}

TEST(SlipAttribution, EncoderOnlyReliabilityAndExclusionAgainstLeastSquares) {
  const data::Platform p = test::simPlatform();
  std::vector<Outcome> out;
  size_t events = 0, found = 0;
  Score ratio;
  for (unsigned seed = 100; seed < 120; ++seed) {
    const test::BenchmarkRun b = test::benchmarkRun(p, seed);
    ratio.add(maxPositionError(b.sim.truth, b.result.trajectory) / test::plainMaxError(p, b.sim));
    for (const test::SlipEvent& e : b.truth) {
      ++events;
      const SlipInterval* best = test::matchingInterval(b.result.slips, e);
      if (!best) continue;
      ++found;
      out.push_back({best->confidence, best->wheel == e.wheel});
    }
  }
  const Reliability rel = reliability(out, true);
  const double ece = rel.ece;
  const size_t right = rel.right, sure_wrong = rel.sure_wrong;
  std::printf("%zu events in %zu logs, %zu detected, wheel right %zu, ECE %.3f, wrong above 0.9: %zu; "
              "robust/plain max error: mean %.3f, worse on %zu logs\n",
              events, ratio.logs, found, right, ece, sure_wrong, ratio.mean(), ratio.worse);
  // Measured 2026-12-18: 80 events in 20 logs, 72 detected, wheel right 66; ECE 0.026 (plain
  // likelihood, tau = 1: 0.059); none wrong above 0.9 (tau = 1: 2); robust / plain max error
  // 0.292 on average at the default gate 0.7 (2026-12-22; 0.75: 0.291; every interval: 0.285),
  // never worse. Issue 20 asks ECE <= 0.05, none wrong above 0.9. Bounds about 25-35 % off
  // (upper bounds on the errors: an improvement does not fail).
  EXPECT_EQ(events, 80u);
  EXPECT_GE(found, 66u);
  EXPECT_GE(right, 60u);
  EXPECT_LT(ece, 0.035);
  EXPECT_EQ(sure_wrong, 0u);
  EXPECT_LT(ratio.mean(), 0.36);
  EXPECT_EQ(ratio.worse, 0u);
}

// exclude_min_confidence: above every confidence no wheel is excluded (the report-only poses,
// bit for bit); in between only the confident intervals change; the fused pass agrees (to
// rounding, as tests/odometry/test_fused_pass.cpp).
TEST(SlipAttribution, ExclusionGateByConfidence) {
  const data::Platform p = test::simPlatform();
  const test::SimLog sim = fourEventLog(p, 7);
  OdometryOptions all, none, gated;
  all.covariance = none.covariance = gated.covariance = false;
  all.exclude_min_confidence = 0.0;  // every interval
  none.exclude_slipping_wheel = false;
  const OdometryResult ra = robustOdometry(p, sim.log, all), rn = robustOdometry(p, sim.log, none);
  ASSERT_GE(ra.slips.size(), 2u);
  double lo = 1, hi = 0;
  for (const SlipInterval& iv : ra.slips) lo = std::min(lo, iv.confidence), hi = std::max(hi, iv.confidence);
  ASSERT_LT(lo, hi);
  gated.exclude_min_confidence = 0.5 * (lo + hi);
  const OdometryResult rg = robustOdometry(p, sim.log, gated);
  size_t confident = 0;
  for (const SlipInterval& iv : ra.slips) confident += iv.confidence >= gated.exclude_min_confidence;
  std::printf("%zu of %zu intervals at confidence >= %.4f\n", confident, ra.slips.size(), gated.exclude_min_confidence);
  ASSERT_GT(confident, 0u);
  ASSERT_LT(confident, ra.slips.size());
  OdometryOptions off = all;
  off.exclude_min_confidence = 1.5;
  const OdometryResult ro = robustOdometry(p, sim.log, off);
  OdometryResult fg;
  fusedOdometry(p, sim.log, gated, fg);
  for (size_t k = 0; k < rn.trajectory.size(); ++k) {
    ASSERT_EQ(ro.trajectory.T_world_body[k].x, rn.trajectory.T_world_body[k].x) << k;
    ASSERT_EQ(ro.trajectory.T_world_body[k].phi, rn.trajectory.T_world_body[k].phi) << k;
    ASSERT_NEAR(fg.trajectory.T_world_body[k].x, rg.trajectory.T_world_body[k].x, 1e-12) << k;  // to rounding
    ASSERT_NEAR(fg.trajectory.T_world_body[k].y, rg.trajectory.T_world_body[k].y, 1e-12) << k;
  }
  // Above every confidence the poses are plain least squares', but the covariance still spreads
  // over each interval's hypotheses (odometry.h, Q_s); without exclusion it does not.
  OdometryOptions off_cov = off, none_cov = none;
  off_cov.covariance = none_cov.covariance = true;
  const OdometryResult roc = robustOdometry(p, sim.log, off_cov), rnc = robustOdometry(p, sim.log, none_cov);
  ASSERT_EQ(roc.trajectory.T_world_body.back().x, rnc.trajectory.T_world_body.back().x);
  const double sd_off = std::sqrt(roc.covariance.back().trace()), sd_none = std::sqrt(rnc.covariance.back().trace());
  std::printf("final position sd: gated off %.4f m, no exclusion %.4f m\n", sd_off, sd_none);
  // Measured 2026-12-22: 0.6404 m against 0.0654 m (the plain poses end up to 0.604 m off).
  EXPECT_GT(sd_off, 0.75 * 0.6404);
  EXPECT_LT(sd_none, 0.1);
  const double e_all = maxPositionError(sim.truth, ra.trajectory), e_none = maxPositionError(sim.truth, rn.trajectory),
               e_gated = maxPositionError(sim.truth, rg.trajectory);
  std::printf("max error: every interval %.5f m, gated %.5f m, none %.5f m\n", e_all, e_gated, e_none);
  EXPECT_NE(e_gated, e_all);
  EXPECT_NE(e_gated, e_none);
}

// Which re-fit inside a slip interval (OdometryOptions::slip_refit), measured on the training
// seeds 120-399 (mean of robust / plain max position error; logs worse than plain least squares;
// the worst ratio) and on the held-out seeds 100-119, for both noise models (docs/slip-real.md).
TEST(SlipAttribution, RefitNamedWheelAgainstPosteriorMean) {
  const data::Platform p = test::simPlatform();
  using Refit = OdometryOptions::SlipRefit;
  auto score = [&](unsigned from, unsigned to, Refit refit, SlipNoise noise) {
    Score sc;
    for (unsigned seed = from; seed < to; ++seed) {
      std::vector<test::SlipEvent> truth;
      const test::SimLog sim = test::benchmarkLog(p, seed, truth);
      OdometryOptions o;
      o.covariance = false;
      o.slip.noise = noise;
      o.slip_refit = refit;
      OdometryOptions plain = o;
      plain.slip.enabled = false;
      const double ratio = maxPositionError(sim.truth, robustOdometry(p, sim.log, o).trajectory) /
                           maxPositionError(sim.truth, robustOdometry(p, sim.log, plain).trajectory);
      sc.add(ratio);
    }
    return sc;
  };
  Score train[2][2], held[2][2];
  for (int noise = 0; noise < 2; ++noise)
    for (int refit = 0; refit < 2; ++refit) {
      const SlipNoise nz = noise ? SlipNoise::learned : SlipNoise::nominal;
      const Refit rf = refit ? Refit::kPosteriorMean : Refit::kNamedWheel;
      train[noise][refit] = score(120, 400, rf, nz), held[noise][refit] = score(100, 120, rf, nz);
      const Score &t = train[noise][refit], &h = held[noise][refit];
      std::printf("%s noise, %s: training mean ratio %.3f (worst %.3f, worse on %zu of %zu); held out %.3f (worst %.3f, "
                  "worse on %zu of %zu)\n",
                  noise ? "learned" : "nominal", refit ? "posterior mean" : "named wheel", t.mean(), t.worst, t.worse,
                  t.logs, h.mean(), h.worst, h.worse, h.logs);
    }
  // Measured 2026-12-22 at the default gate 0.7 (nominal; learned): training named 0.281 /
  // worst 2.710 / worse on 8 (0.270 / 1.597 / 7), posterior mean 0.287 / 1.813 / 8 (0.279 /
  // 1.597 / 8); held out named 0.292 / 0.986 / 0 (0.294 / 0.978 / 0), mean 0.301 / 1.014 / 1
  // (0.304 / 1.000 / 1). At gate 0.75 the nominal model's named worst was 1.775; ungated
  // (2026-12-18) 3.377, and the mean's 1.892. The named wheel stays the default (lower mean, no
  // held-out log worse). Bounds ~10 % above the measured figures.
  EXPECT_EQ(OdometryOptions{}.slip_refit, Refit::kNamedWheel);
  EXPECT_LT(train[0][0].mean(), 0.32);
  EXPECT_LT(train[0][1].mean(), 0.32);
  EXPECT_LT(std::abs(train[0][0].mean() - train[0][1].mean()), 0.02);
  EXPECT_LT(train[0][0].worst, 3.0);
  EXPECT_LT(train[0][1].worst, 2.0);
  EXPECT_LE(train[0][0].worse, 10u);
  EXPECT_EQ(held[0][0].worse, 0u);
  EXPECT_LE(held[0][1].worse, 1u);
  EXPECT_LT(held[0][1].worst, 1.03);
}

// The sample rate: the benchmark's held-out seeds 100-119 logged at 100 Hz to 1 kHz (the encoder
// log made outside omniloc that issue 20 describes is 1 kHz). The smoothness evidence's rates
// are taken over 10 ms bins (SlipOptions::attribution_bin_s); on per-increment rates the rate
// differences at 1 kHz are quantisation noise and the tempered posterior (fitted at 100 Hz)
// names wrong wheels with confidence near 1.
TEST(SlipAttribution, SampleRateDoesNotSharpenThePosterior) {
  const data::Platform p = test::simPlatform();
  struct Figures {
    test::Reliability rel;
    Score ratio;
    size_t found = 0;
  };
  auto run = [&](double rate_hz, double bin_s) {
    Figures f;
    std::vector<test::Outcome> out;
    for (unsigned seed = 100; seed < 120; ++seed) {
      OdometryOptions o;
      o.slip.attribution_bin_s = bin_s;
      const test::BenchmarkRun b = test::benchmarkRun(p, seed, o, rate_hz);
      for (const test::SlipEvent& e : b.truth)
        if (const SlipInterval* iv = test::matchingInterval(b.result.slips, e))
          out.push_back({iv->confidence, iv->wheel == e.wheel});
      f.ratio.add(maxPositionError(b.sim.truth, b.result.trajectory) / test::plainMaxError(p, b.sim));
    }
    f.found = out.size();
    f.rel = test::reliability(out, false);
    std::printf("%4.0f Hz, %s: %zu detected, right %zu, ECE %.3f, wrong above 0.9: %zu; robust / plain %.3f (worst %.3f, "
                "worse on %zu)\n",
                rate_hz, bin_s > 0 ? "10 ms bins" : "per increment", f.found, f.rel.right, f.rel.ece, f.rel.sure_wrong,
                f.ratio.mean(), f.ratio.worst, f.ratio.worse);
    return f;
  };
  const Figures at100 = run(100, 0.01);
  const Figures at500 = run(500, 0.01), at1k = run(1000, 0.01);
  const Figures raw500 = run(500, 0.0), raw1k = run(1000, 0.0);
  // Measured 2026-12-22 (detected, right, ECE, wrong above 0.9; robust / plain, worst, worse):
  //   100 Hz                 72, 66, 0.026, 0; 0.292, 0.986, 0 (bins of one increment)
  //   500 Hz, 10 ms bins     70, 65, 0.042, 0; 0.304, 0.971, 0
  //   1 kHz, 10 ms bins      70, 64, 0.052, 0; 0.350, 0.903, 0
  //   500 Hz, per increment  70, 37, 0.332, 16; 0.808, 1.661, 5
  //   1 kHz, per increment   70, 25, 0.567, 34; 1.343, 4.052, 11
  EXPECT_EQ(at100.rel.right, 66u);
  for (const Figures* f : {&at500, &at1k}) {
    EXPECT_GE(f->rel.right, static_cast<size_t>(0.85 * static_cast<double>(f->found)));
    EXPECT_LT(f->rel.ece, 0.065);
    EXPECT_EQ(f->rel.sure_wrong, 0u);
    EXPECT_EQ(f->ratio.worse, 0u);
    EXPECT_LT(f->ratio.mean(), 0.45);
  }
  EXPECT_GT(raw1k.rel.ece, 0.3);
  EXPECT_GE(raw1k.rel.sure_wrong, 10u);
  EXPECT_GT(raw500.rel.ece, 0.15);
}

// What perfect slip handling does to the same metric: the oracle knows every event's increments
// and wheel (truth replaces the detected intervals, one-hot posterior). With radii 1.5 % off it
// is still worse than plain least squares on some logs, because there a slip's least-squares
// error partly cancels the drift of the radius errors; with the same logs at nominal radii it is
// never worse. So "never worse on every recording" in max position error is out of reach of
// any attribution once radii are off; what slip handling can be held to is its mean and the
// oracle's count (docs/slip-real.md).
TEST(SlipAttribution, PerfectSlipHandlingLosesWhereRadiusDriftCancelsSlip) {
  const data::Platform p = test::simPlatform();
  Score handled[2], oracle[2];  // radii 1.5 % off, nominal
  for (int nominal = 0; nominal < 2; ++nominal)
    for (unsigned seed = 120; seed < 400; ++seed) {
      std::vector<test::SlipEvent> truth;
      const test::SimLog sim = test::benchmarkLog(p, seed, truth, nominal ? 0.0 : 0.015);
      OdometryOptions o, plain, perfect;
      o.covariance = plain.covariance = perfect.covariance = false;
      plain.slip.enabled = false;
      perfect.identify_slip_wheels = [&truth](const DecodedEncoders& dec, std::vector<SlipInterval>& slips) {
        slips.clear();
        for (const test::SlipEvent& e : truth) {  // increment k spans (t_(k-1), t_k], t_k = k / 100 Hz
          SlipInterval iv;
          iv.first = static_cast<size_t>(std::floor(e.t_start_s * 100.0)) + 1;
          iv.last = std::min(dec.size() - 1, static_cast<size_t>(std::ceil(e.t_end_s * 100.0)));
          iv.t_start_s = dec.t_s[iv.first - 1], iv.t_end_s = dec.t_s[iv.last];
          iv.wheel = e.wheel, iv.confidence = 1.0;
          iv.wheel_probability.assign(4, 0.0);
          iv.wheel_probability[static_cast<size_t>(e.wheel)] = 1.0;
          slips.push_back(iv);
        }
      };
      const double e_plain = maxPositionError(sim.truth, robustOdometry(p, sim.log, plain).trajectory);
      handled[nominal].add(maxPositionError(sim.truth, robustOdometry(p, sim.log, o).trajectory) / e_plain);
      oracle[nominal].add(maxPositionError(sim.truth, robustOdometry(p, sim.log, perfect).trajectory) / e_plain);
    }
  for (int nominal = 0; nominal < 2; ++nominal)
    std::printf("radii %s: robust / plain %.4f (worst %.3f), worse on %zu of %zu; perfect handling %.4f (worst %.3f), "
                "worse on %zu\n",
                nominal ? "nominal" : "1.5 % off", handled[nominal].mean(), handled[nominal].worst,
                handled[nominal].worse, handled[nominal].logs, oracle[nominal].mean(), oracle[nominal].worst,
                oracle[nominal].worse);
  // Measured 2026-12-22 (seeds 120-399): radii 1.5 % off, robust (default gate 0.7) 0.276
  // (worst 1.60) worse on 7 (every interval excluded: 0.287, worst 3.38, 9), perfect 0.249
  // (worst 1.57) worse on 7; nominal radii, robust 0.095 (worst 1.30) worse on 2 (every
  // interval: 0.071, 1), perfect 0.0014 worse on none.
  EXPECT_GE(oracle[0].worse, 4u);
  EXPECT_LE(oracle[0].worse, 10u);
  EXPECT_GT(oracle[0].worst, 1.3);
  EXPECT_LT(oracle[0].mean(), 0.28);
  EXPECT_EQ(oracle[1].worse, 0u);
  EXPECT_LT(oracle[1].mean(), 0.002);
  EXPECT_LE(handled[0].worse, oracle[0].worse + 3);
  EXPECT_LE(handled[1].worse, 3u);
  EXPECT_LT(handled[1].mean(), 0.12);
}

// The posterior mean's two ends: a uniform posterior (the history cannot tell) gives plain least
// squares (xi_LS = sum_h n_h^2 xi^(-h), n_h^2 = 1/4 on the paper's layout), a sure one the named
// wheel's fit; the fused pass agrees with the reference pass.
TEST(SlipAttribution, PosteriorMeanSpansLeastSquaresAndTheNamedFit) {
  const data::Platform p = test::simPlatform();
  const test::SimLog sim = fourEventLog(p, 7);
  OdometryOptions mean, named, plain;
  mean.covariance = named.covariance = plain.covariance = false;
  mean.slip_refit = OdometryOptions::SlipRefit::kPosteriorMean;
  mean.exclude_min_confidence = named.exclude_min_confidence = 0.0;  // every interval re-fitted
  plain.slip.enabled = false;
  auto posterior = [](std::vector<double> w) {
    return [w](const DecodedEncoders&, std::vector<SlipInterval>& slips) {
      for (SlipInterval& iv : slips) iv.wheel_probability = w;
    };
  };
  OdometryOptions uniform = mean, sure = mean;
  uniform.identify_slip_wheels = posterior({0.25, 0.25, 0.25, 0.25});
  const OdometryResult rp = robustOdometry(p, sim.log, plain), ru = robustOdometry(p, sim.log, uniform);
  const OdometryResult rn = robustOdometry(p, sim.log, named), rm = robustOdometry(p, sim.log, mean);
  ASSERT_GE(rn.slips.size(), 2u);
  sure.identify_slip_wheels = [&](const DecodedEncoders&, std::vector<SlipInterval>& slips) {
    for (SlipInterval& iv : slips) {
      iv.wheel_probability.assign(4, 0.0);
      iv.wheel_probability[static_cast<size_t>(iv.wheel)] = 1.0;
    }
  };
  const OdometryResult rs = robustOdometry(p, sim.log, sure);
  OdometryResult fm;
  fusedOdometry(p, sim.log, mean, fm);
  double d_uniform = 0, d_sure = 0, d_fused = 0, d_mean_named = 0;
  for (size_t k = 0; k < rp.trajectory.size(); ++k) {
    auto dist = [&](const data::Trajectory& a, const data::Trajectory& b) {
      return std::hypot(a.T_world_body[k].x - b.T_world_body[k].x, a.T_world_body[k].y - b.T_world_body[k].y);
    };
    d_uniform = std::max(d_uniform, dist(ru.trajectory, rp.trajectory));
    d_sure = std::max(d_sure, dist(rs.trajectory, rn.trajectory));
    d_fused = std::max(d_fused, dist(fm.trajectory, rm.trajectory));
    d_mean_named = std::max(d_mean_named, dist(rm.trajectory, rn.trajectory));
  }
  std::printf("max |uniform - plain| %.3g m, |sure - named| %.3g m, |fused - reference| %.3g m, |mean - named| %.3g m\n",
              d_uniform, d_sure, d_fused, d_mean_named);
  EXPECT_LT(d_uniform, 1e-12);
  EXPECT_LT(d_sure, 1e-12);
  EXPECT_LT(d_fused, 1e-12);
  EXPECT_GT(d_mean_named, 1e-6);  // the case has intervals that are not sure
}

}  // namespace
}  // namespace omniloc::odometry
