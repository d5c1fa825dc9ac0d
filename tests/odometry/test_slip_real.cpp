// Slip detection on the real OptiOdom omni4 sessions (data/examples/, imported by the
// optiodom_sessions fixture) against their motion capture (odometry/slip_reference.h): the
// flagged share of driving time with the nominal and the learned residual noise model, and what
// the reference sees. Figures measured on 2026-12-18 (docs/slip-real.md); bounds about 25 % off.

#include <omniloc/fusion/validation.h>
#include <omniloc/live/live.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_reference.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/optiodom_runs.h"
#include "support/temp_dir.h"

namespace omniloc::odometry {
namespace {

struct SessionFigures {
  const char* name;
  double nominal_flagged, learned_flagged;  // percent of driving time, measured
  size_t body_events;                       // reference events, all body deviations
};

// square 1205, square 1715, circular 1015, circular 1547.
constexpr SessionFigures kSessions[] = {{"optiodom-omni4-square", 8.50, 4.26, 12},
                                        {"optiodom-omni4-square-080920201715", 8.16, 3.47, 26},
                                        {"optiodom-omni4-circular-080920201015", 12.31, 0.41, 12},
                                        {"optiodom-omni4-circular-080920201547", 3.62, 0.32, 21}};

SlipDetectionScore check(const fusion::Session& session, SlipNoise noise, size_t* wheel_events = nullptr) {
  SlipDetectionScore sum;
  SlipOptions opt;
  opt.noise = noise;
  for (const data::Dataset& d : session.runs) {
    const DecodedEncoders dec = decodeEncoders(d.encoders, d.platform);
    SlipNoiseModel model;
    const std::vector<SlipInterval> slips = detectSlip(dec, d.platform, opt, &model);
    // automatic (the default) learns on every omni4 run: the nominal test would false-alarm at
    // 106-3606 times the stated rate (measured 2026-12-22).
    EXPECT_EQ(model.kind, noise == SlipNoise::automatic ? SlipNoise::learned : noise) << d.folder << ": " << model.note;
    if (noise == SlipNoise::automatic) {
      EXPECT_GT(model.nominal_alarm_ratio, 80.0) << d.folder;
    }
    sum += scoreSlipDetection(referenceSlip(dec, *d.groundtruth, d.platform), slips);
  }
  if (wheel_events) *wheel_events = sum.wheel_events;
  return sum;
}

// The default (automatic) is the learned model on every run, so it flags what learned flags.
TEST(SlipReal, LearnedNoiseFlagsUnderFivePercentOfDrivingOnEverySession) {
  for (const SessionFigures& f : kSessions) {
    SCOPED_TRACE(f.name);
    const fusion::Session session = fusion::loadSession(std::string(OMNILOC_OPTIODOM_DIR) + "/" + f.name);
    size_t wheel_events = 0;
    const SlipDetectionScore nominal = check(session, SlipNoise::nominal);
    const SlipDetectionScore learned = check(session, SlipNoise::learned, &wheel_events);
    const SlipDetectionScore automatic = check(session, SlipNoise::automatic);
    EXPECT_EQ(automatic.flagged_s, learned.flagged_s);  // the default
    const double pn = 100 * nominal.flagged_s / nominal.driving_s, pl = 100 * learned.flagged_s / learned.driving_s;
    std::printf("%s: %.0f s driving, flagged nominal %.2f %%, learned %.2f %%; reference: %zu body, %zu wheel events\n",
                f.name, learned.driving_s, pn, pl, learned.body_events, wheel_events);
    EXPECT_LE(pl, 5.0);  // the acceptance bound (issue 20)
    EXPECT_LE(pl, 1.25 * f.learned_flagged);
    EXPECT_GE(pn, 0.75 * f.nominal_flagged);
    EXPECT_LE(pn, 1.25 * f.nominal_flagged);
    // What the motion capture sees beyond 5 sigma is the body's deviation, never one wheel's.
    EXPECT_EQ(wheel_events, 0u);
    EXPECT_GE(learned.body_events, f.body_events * 3 / 4);
    EXPECT_LE(learned.body_events, f.body_events * 5 / 4 + 1);
  }
}

// The command: the library's figures in its --json; a three-wheel session is refused by name.
TEST(SlipReal, SlipcheckCommandMatchesTheLibraryAndRefusesThreeWheels) {
  const std::string dir = OMNILOC_OPTIODOM_DIR;
  const test::TempDir tmp;
  const std::string json = (tmp.path() / "slipcheck.json").string(), log = (tmp.path() / "log.txt").string();
  const std::string square = dir + "/optiodom-omni4-square";
  ASSERT_EQ(std::system((std::string(OMNILOC_BINARY) + " slipcheck " + square + " --slip-noise learned --json " + json +
                         " > " + log + " 2>&1")
                            .c_str()),
            0);
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(json));
  const SlipDetectionScore lib = check(fusion::loadSession(square), SlipNoise::learned);
  EXPECT_NEAR(j.at("total").at("flagged_fraction").get<double>(), lib.flagged_s / lib.driving_s, 1e-12);
  EXPECT_EQ(j.at("total").at("body_events").get<size_t>(), lib.body_events);
  EXPECT_EQ(j.at("runs").size(), 4u);

  const int rc = std::system((std::string(OMNILOC_BINARY) + " slipcheck " + dir +
                              "/optiodom-omni3-square-221220201934 > " + log + " 2>&1")
                                 .c_str());
  EXPECT_NE(rc, 0);
  std::stringstream out;
  out << std::ifstream(log).rdbuf();
  EXPECT_NE(out.str().find("platform.yaml"), std::string::npos) << out.str();
  EXPECT_NE(out.str().find("needs 4 wheels"), std::string::npos) << out.str();
}

// Slip handling on all 32 runs of the four sessions (uncalibrated, anchored, no alignment): max
// position error of robustOdometry at the default gate (0.7, SlipSim.ExclusionGateChosenOnBothGenerators)
// and with every interval excluded, against plain least squares. Neither is never worse, which
// is why replay keeps plain least squares unless --robust (docs/slip-real.md).
TEST(SlipReal, RobustOdometryOnAllOmni4RunsAgainstPlainLeastSquares) {
  OdometryOptions every, inertia, inertia_mean;
  every.exclude_min_confidence = 0.0;
  inertia.slip = inertia_mean.slip = SlipOptions::withInertia();
  inertia_mean.slip_refit = OdometryOptions::SlipRefit::kPosteriorMean;
  const OdometryOptions variants[4] = {OdometryOptions{}, every, inertia, inertia_mean};
  const char* labels[4] = {"default gate", "every interval excluded", "inertia, default gate", "inertia, posterior mean"};
  double sum[4] = {0, 0, 0, 0}, worst[4] = {0, 0, 0, 0};
  size_t worse[4] = {0, 0, 0, 0}, runs = 0;
  for (const SessionFigures& f : kSessions) {
    const fusion::Session session = fusion::loadSession(std::string(OMNILOC_OPTIODOM_DIR) + "/" + f.name);
    for (const data::Dataset& d : session.runs) {
      const double e_ls = test::scoreDeadReckoning(d, deadReckon(d.platform, d.encoders)).ate_m.max;
      for (int v = 0; v < 4; ++v) {
        const double r =
            test::scoreDeadReckoning(d, robustOdometry(d.platform, d.encoders, variants[v]).trajectory).ate_m.max / e_ls;
        sum[v] += r, worst[v] = std::max(worst[v], r), worse[v] += r > 1;
      }
      ++runs;
    }
  }
  for (int v = 0; v < 4; ++v)
    std::printf("%s: mean ratio to plain %.4f, worst %.4f, worse on %zu of %zu runs\n", labels[v], sum[v] / runs,
                worst[v], worse[v], runs);
  // Measured 2026-12-22 with the automatic noise model (learned on every run): default gate
  // (0.7) 0.9911, worst 1.0132, worse on 7 of 32 (0.75: 0.9910); every interval 0.9909, 1.0210, 7; the inertia
  // evidence (SlipOptions::withInertia) 0.9919, 1.0223, 9 at the gate, 0.9922, 1.0189, 10 with
  // the posterior mean. With the nominal model: 0.9933, 1.0527, 6; 0.9885, 1.0685, 8; 0.9949,
  // 1.0310, 9; 0.9949, 1.0278, 10. On this robot every variant moves the error by a few per
  // cent of errors that calibration explains.
  ASSERT_EQ(runs, 32u);
  EXPECT_NEAR(sum[0] / runs, 0.9911, 0.004);
  EXPECT_LT(worst[0], 1.017);
  EXPECT_LE(worse[0], 9u);
  EXPECT_GT(worst[1], worst[0]);
  EXPECT_NEAR(sum[2] / runs, 0.9919, 0.004);
  EXPECT_LT(worst[2], 1.028);
}

}  // namespace
}  // namespace omniloc::odometry

namespace omniloc::odometry {
namespace {

// Share of time [%] that live's slip window is above z* over a run fed as a stream.
// The tracker: `tracker` if given (made with `options`), else a new one.
double liveFlagged(const data::Dataset& d, const live::LiveOptions& options, live::LiveTracker* given = nullptr) {
  std::optional<live::LiveTracker> own;
  if (!given) own.emplace(d.platform, options);
  live::LiveTracker& tracker = given ? *given : *own;
  const data::EncoderLog& log = d.encoders;
  const auto n = static_cast<size_t>(log.wheel_count);
  double flagged = 0;
  bool slipping = false;
  for (size_t k = 0; k < log.size(); ++k) {
    live::EncoderSample s;
    s.t_encoder_s = log.t_encoder_s[k];
    s.ticks.assign(log.ticks.begin() + static_cast<long>(k * n), log.ticks.begin() + static_cast<long>((k + 1) * n));
    tracker.addEncoder(s);
    if (k > 0 && slipping) flagged += log.t_encoder_s[k] - log.t_encoder_s[k - 1];
    slipping = tracker.slip().slipping();
  }
  return 100 * flagged / (log.t_encoder_s.back() - log.t_encoder_s.front());
}

// Live (LiveOptions::slip.noise, default automatic): the noise model learned on the stream so
// far, refitted every 10 s, against the nominal model and against the model learned offline on
// the whole run, on the 32 runs of the four sessions. A model learned on one run does not serve
// another (printed: run 1's model on the others); the learned bias is the run's.
TEST(SlipReal, LiveSlipNoiseLearnedOnTheStream) {
  const std::string dir = std::string(OMNILOC_OPTIODOM_DIR) + "/";
  live::LiveOptions nominal, offline, from_run1;
  nominal.slip.noise = offline.slip.noise = from_run1.slip.noise = SlipNoise::nominal;
  double worst_stream = 0;
  std::optional<SlipNoiseModel> run1;
  for (const SessionFigures& f : kSessions) {
    const fusion::Session session = fusion::loadSession(dir + f.name);
    double sum[4] = {0, 0, 0, 0};
    for (const data::Dataset& d : session.runs) {
      SlipOptions so;
      so.noise = SlipNoise::automatic;
      offline.fixed_slip_noise = slipNoiseModel(decodeEncoders(d.encoders, d.platform), d.platform, so);
      if (!run1) run1 = offline.fixed_slip_noise;
      from_run1.fixed_slip_noise = run1;
      live::LiveTracker stream(d.platform, live::LiveOptions{});
      sum[0] += liveFlagged(d, nominal);
      sum[1] += liveFlagged(d, live::LiveOptions{}, &stream);
      sum[2] += liveFlagged(d, offline);
      sum[3] += liveFlagged(d, from_run1);
      EXPECT_EQ(stream.slipNoise().kind, SlipNoise::learned) << d.folder;
    }
    const double runs = static_cast<double>(session.runs.size());
    std::printf("%s (%zu runs): live flags %.2f %% of the time with the nominal model, %.2f %% learned on the stream, "
                "%.2f %% learned offline on the run, %.2f %% with square 1205 run 1's model\n",
                f.name, session.runs.size(), sum[0] / runs, sum[1] / runs, sum[2] / runs, sum[3] / runs);
    worst_stream = std::max(worst_stream, sum[1] / runs);
    EXPECT_LT(sum[1], 0.9 * sum[0]);
  }
  // Measured 2026-12-22 (per session: nominal / stream / offline / run 1's): square 1205 9.70 /
  // 8.11 / 6.39 / 13.47 %, square 1715 9.59 / 8.00 / 5.92 / 13.27, circular 1015 8.18 / 3.45 /
  // 0.60 / 9.32, circular 1547 2.20 / 0.95 / 0.47 / 8.50. The stream learns from 30 s on, so
  // half of these 58 s runs is nominal.
  EXPECT_LE(worst_stream, 9.0);
}

}  // namespace
}  // namespace omniloc::odometry
