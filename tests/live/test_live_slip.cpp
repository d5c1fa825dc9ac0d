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
  LiveTracker tracker(platform, camera, options);
  test::legacy::LiveSlipWindow old(platform, options.slip_window_s, options.slip_radius_tolerance,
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
