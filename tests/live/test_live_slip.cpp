// LiveTracker's slip state through odometry/slip_window.h against the window test live had
// before (support/legacy_odometry.h LiveSlipWindow): the same z, per-wheel sums and levels to
// rounding, the same slipping decisions, on a simulated encoder stream with slips.

#include <omniloc/data/camera.h>
#include <omniloc/live/live.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/slip_window.h>

#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "support/legacy_odometry.h"
#include "support/slip_sim.h"
#include "support/temp_dir.h"

namespace omniloc::live {
namespace {

TEST(LiveSlipWindow, SameAsBeforeOnSimulatedStream) {
  const data::Platform platform = data::readPlatform(test::sourceDir() / "tests/live/platform.yaml");
  const data::CameraModel camera = data::readCamera(test::sourceDir() / "tests/live/camera.yaml");
  test::SimOptions so;
  so.seed = 11;
  so.duration_s = 40;
  so.rate_hz = 500;
  so.slips = {{8.0, 9.5, 0, 1.0, 4.0}, {20.0, 21.0, 1, 0.4, 0.0}, {30.0, 30.6, 3, 1.0, -3.0}};
  const test::SimLog sim = test::simulate(platform, so);
  LiveOptions options;
  options.slip.noise = odometry::SlipNoise::nominal;  // the window live had before
  LiveTracker tracker(platform, camera, options);
  test::legacy::LiveSlipWindow old(platform, options.slip.window_s, options.slip.radius_tolerance,
                                   tracker.slip().z_threshold);
  const data::EncoderLog& log = sim.log;
  const size_t n = static_cast<size_t>(log.wheel_count);
  ASSERT_EQ(n, 4u);
  double worst_z = 0, worst_residual = 0, worst_level = 0;
  size_t slipping = 0, samples = 0;
  for (size_t k = 0; k < log.size(); ++k) {
    EncoderSample s;
    s.t_encoder_s = log.t_encoder_s[k];
    s.ticks.assign(log.ticks.begin() + static_cast<long>(k * n), log.ticks.begin() + static_cast<long>((k + 1) * n));
    tracker.addEncoder(s);
    if (k == 0) continue;
    Eigen::VectorXd dtheta(4);  // LiveTracker's increment (no wheel-travel terms on this platform)
    for (size_t i = 0; i < n; ++i)
      dtheta(static_cast<Eigen::Index>(i)) =
          static_cast<double>(odometry::countDelta(log.ticks[(k - 1) * n + i], log.ticks[k * n + i], platform.encoder_bits)) *
          platform.radPerCount();
    old.push(s.t_encoder_s, dtheta);
    const SlipState& now = tracker.slip();
    worst_z = std::max(worst_z, std::abs(now.z - old.z) / std::max(1.0, old.z));
    for (size_t i = 0; i < n; ++i) {
      worst_residual = std::max(worst_residual, std::abs(now.residual_rad[i] - old.residual_rad[i]));
      worst_level = std::max(worst_level, std::abs(now.level[i] - old.level[i]) / std::max(1.0, old.level[i]));
    }
    EXPECT_EQ(now.slipping(), old.z > now.z_threshold) << "sample " << k;
    slipping += now.slipping();
    ++samples;
  }
  std::printf("%zu samples, %zu slipping: max |z new - old| %.3g (relative above 1), per-wheel sum %.3g rad, level %.3g\n",
              samples, slipping, worst_z, worst_residual, worst_level);
  EXPECT_GT(slipping, 100u);  // the slips are seen
  EXPECT_LE(worst_z, 1e-12);
  EXPECT_LE(worst_residual, 1e-12);
  EXPECT_LE(worst_level, 1e-12);
}

// The noise model learned on the stream (LiveOptions::slip.noise, default automatic): with
// roller ripple at a real robot's speed the nominal window false-alarms and the stream switches
// to the learned model; without ripple (radii 1 % off) it keeps the nominal one and flags what
// the nominal window flags, sample for sample. Each with the three slips of the test above.
TEST(LiveSlipWindow, LearnsOnTheStreamWhereTheNominalModelFails) {
  const data::Platform platform = data::readPlatform(test::sourceDir() / "tests/live/platform.yaml");
  for (bool ripple : {true, false}) {
    SCOPED_TRACE(ripple ? "ripple" : "no ripple");
    test::SimOptions so = test::slowDrive(11, 120);
    so.rate_hz = 500;
    if (ripple) so = test::withRipple(so);
    so.slips = {{48.0, 49.5, 0, 1.0, 4.0}, {70.0, 71.0, 1, 0.4, 0.0}, {90.0, 90.6, 3, 1.0, -3.0}};
    const test::SimLog sim = test::simulate(platform, so);
    LiveOptions nominal;
    nominal.slip.noise = odometry::SlipNoise::nominal;
    LiveTracker fixed(platform, nominal), stream(platform, LiveOptions{});
    const data::EncoderLog& log = sim.log;
    const auto n = static_cast<size_t>(log.wheel_count);
    double flagged[2] = {0, 0}, in_slip[2] = {0, 0};
    size_t differ = 0;
    for (size_t k = 0; k < log.size(); ++k) {
      EncoderSample s;
      s.t_encoder_s = log.t_encoder_s[k];
      s.ticks.assign(log.ticks.begin() + static_cast<long>(k * n), log.ticks.begin() + static_cast<long>((k + 1) * n));
      fixed.addEncoder(s);
      stream.addEncoder(s);
      bool slip = false;
      for (const test::SlipEvent& e : so.slips) slip = slip || (s.t_encoder_s >= e.t_start_s && s.t_encoder_s <= e.t_end_s);
      const bool f[2] = {fixed.slip().slipping(), stream.slip().slipping()};
      for (int m = 0; m < 2; ++m) (slip ? in_slip : flagged)[m] += f[m] ? 1.0 / so.rate_hz : 0.0;
      differ += f[0] != f[1];
    }
    std::printf("%s: outside the slips nominal flags %.2f s, the stream %.2f s; inside (3.1 s) %.2f / %.2f s; %s\n",
                ripple ? "ripple" : "no ripple", flagged[0], flagged[1], in_slip[0], in_slip[1],
                odometry::describe(stream.slipNoise()).c_str());
    if (ripple) {
      EXPECT_EQ(stream.slipNoise().kind, odometry::SlipNoise::learned);
      EXPECT_LT(flagged[1], 0.3 * flagged[0]);  // measured 3.51 s against 15.00 s, most of it before 30 s
    } else {
      EXPECT_EQ(stream.slipNoise().kind, odometry::SlipNoise::nominal);
      EXPECT_EQ(differ, 0u);
    }
    EXPECT_GT(in_slip[1], 1.0);  // the slips are still seen
  }
}

// The streaming window flags what slip.h's test flags: a clear spin on one wheel, nothing at rest.
TEST(SlipWindow, FlagsASpinNotRest) {
  const data::Platform p = test::simPlatform();
  const odometry::SlipWindowModel model(odometry::nullVector(data::wheelJacobian(p.layout())),
                                        odometry::nominalSlipNoise(p, 0.01), odometry::slipThreshold(1.0, 0.078125));
  odometry::SlipWindow w(model, 0.078125);  // 10 samples at 128 Hz (exact in binary)
  const double rest[4] = {0, 0, 0, 0}, spin[4] = {0.05, 0, 0, 0};
  for (int k = 1; k <= 50; ++k) EXPECT_FALSE(w.push(k / 128.0, rest));
  EXPECT_EQ(w.size(), 10u);  // t_j > t - window_s
  EXPECT_TRUE(w.push(51 / 128.0, spin));
  EXPECT_NEAR(w.sum(), model.n[0] * 0.05, 1e-15);
  EXPECT_THROW(odometry::SlipWindow(model, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::live
