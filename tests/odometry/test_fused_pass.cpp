// fusedOdometry (one streaming pass after decoding) against the multi-pass reference
// robustOdometry: the same poses (to rounding), covariances, slip intervals and glitches on the
// bundled real runs and on simulated logs with injected slip and glitches.

#include <omniloc/data/dataset.h>
#include <omniloc/odometry/odometry.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "support/optiodom_runs.h"
#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

// Max |pose difference| over the trajectory; slips and glitches compared exactly.
double expectSame(const data::Platform& p, const data::EncoderLog& log, const OdometryOptions& o) {
  const OdometryResult ref = robustOdometry(p, log, o);
  OdometryResult fused;
  fusedOdometry(p, log, o, fused);
  EXPECT_EQ(fused.decoded.t_s, ref.decoded.t_s);
  EXPECT_EQ(fused.decoded.excluded, ref.decoded.excluded);
  EXPECT_EQ(fused.decoded.glitches.size(), ref.decoded.glitches.size());
  for (size_t g = 0; g < std::min(fused.decoded.glitches.size(), ref.decoded.glitches.size()); ++g) {
    EXPECT_EQ(fused.decoded.glitches[g].kind, ref.decoded.glitches[g].kind);
    EXPECT_EQ(fused.decoded.glitches[g].sample, ref.decoded.glitches[g].sample);
    EXPECT_EQ(fused.decoded.glitches[g].last_sample, ref.decoded.glitches[g].last_sample);
    EXPECT_EQ(fused.decoded.glitches[g].wheel, ref.decoded.glitches[g].wheel);
  }
  EXPECT_EQ(fused.slips.size(), ref.slips.size());
  for (size_t s = 0; s < std::min(fused.slips.size(), ref.slips.size()); ++s) {
    EXPECT_EQ(fused.slips[s].first, ref.slips[s].first);
    EXPECT_EQ(fused.slips[s].last, ref.slips[s].last);
    EXPECT_EQ(fused.slips[s].wheel, ref.slips[s].wheel);
    EXPECT_EQ(fused.slips[s].peak_rad, ref.slips[s].peak_rad);
    EXPECT_EQ(fused.slips[s].wheel_probability, ref.slips[s].wheel_probability);
  }
  EXPECT_EQ(fused.held_samples, ref.held_samples);
  EXPECT_EQ(fused.trajectory.t_s, ref.trajectory.t_s);
  EXPECT_EQ(fused.trajectory.size(), ref.trajectory.size());
  EXPECT_EQ(fused.covariance.size(), ref.covariance.size());
  double dmax = 0, cmax = 0;
  for (size_t k = 0; k < std::min(fused.trajectory.size(), ref.trajectory.size()); ++k) {
    const auto &a = fused.trajectory.T_world_body[k], &b = ref.trajectory.T_world_body[k];
    dmax = std::max({dmax, std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.phi - b.phi)});
  }
  for (size_t k = 0; k < std::min(fused.covariance.size(), ref.covariance.size()); ++k)
    cmax = std::max(cmax, (fused.covariance[k] - ref.covariance[k]).cwiseAbs().maxCoeff() /
                              std::max(1e-30, ref.covariance[k].cwiseAbs().maxCoeff()));
  // docs/odometry-speed.md: covariances bit-identical; poses bit-identical except with the
  // wheel exclusion without the covariance pass, where they differ by at most 1.5e-14 m (rad).
  EXPECT_LE(dmax, 2e-14);
  if (o.covariance || !o.exclude_slipping_wheel) {
    EXPECT_EQ(dmax, 0.0);
  }
  EXPECT_EQ(cmax, 0.0);
  std::printf("%zu samples, %zu slip intervals, %zu glitches: max pose difference %.3g, covariance %.3g (relative)\n",
              ref.trajectory.size(), ref.slips.size(), ref.decoded.glitches.size(), dmax, cmax);
  return dmax;
}

OdometryOptions withCovariance(bool on) {
  OdometryOptions o;
  o.covariance = on;
  return o;
}

TEST(Fused, SameAsReferenceOnRealRuns) {
  test::TempDir dir;
  const auto folders = test::importOptiOdomRuns(dir.path());
  size_t slips = 0;
  for (const auto& folder : folders) {
    SCOPED_TRACE(folder.string());
    const data::Dataset d = data::loadDataset(folder);
    expectSame(d.platform, d.encoders, withCovariance(true));
    expectSame(d.platform, d.encoders, withCovariance(false));
    OdometryOptions report_only = withCovariance(true);
    report_only.exclude_slipping_wheel = false;
    report_only.decode.report_only = true;
    expectSame(d.platform, d.encoders, report_only);
    slips += robustOdometry(d.platform, d.encoders).slips.size();
  }
  EXPECT_GT(slips, 0u);  // the comparison covers slip intervals
}

TEST(Fused, SameAsReferenceOnSimulatedSlip) {
  for (unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    test::SimOptions o;
    o.seed = seed;
    o.slips = {{8.0, 9.5, 0, 1.0, 4.0}, {20.0, 21.0, 1, 0.4, 0.0}, {33.0, 35.0, 2, 1.0, -3.0}, {47.0, 47.8, 3, 0.2, 0.0}};
    const test::SimLog sim = test::simulate(test::simPlatform(), o);
    expectSame(test::simPlatform(), sim.log, withCovariance(true));
    expectSame(test::simPlatform(), sim.log, withCovariance(false));
    EXPECT_EQ(robustOdometry(test::simPlatform(), sim.log).slips.size(), o.slips.size());
  }
}

// omniloc replay without --robust: slips reported only, a hook renames their wheels (camera).
TEST(Fused, SameAsReferenceWithWheelHookReportOnly) {
  test::SimOptions so;
  so.seed = 3;
  so.slips = {{8.0, 9.5, 0, 1.0, 4.0}, {20.0, 21.0, 1, 0.4, 0.0}};
  const test::SimLog sim = test::simulate(test::simPlatform(), so);
  OdometryOptions o = withCovariance(true);
  o.exclude_slipping_wheel = false;
  o.decode.report_only = true;
  size_t calls = 0;
  o.identify_slip_wheels = [&calls](const DecodedEncoders& dec, std::vector<SlipInterval>& slips) {
    ++calls;
    ASSERT_GT(dec.size(), 0u);
    for (SlipInterval& s : slips) s.wheel = (s.wheel + 1) % 4;
  };
  expectSame(test::simPlatform(), sim.log, o);
  EXPECT_EQ(calls, 2u);  // once per pass
  OdometryResult r;
  fusedOdometry(test::simPlatform(), sim.log, o, r);
  ASSERT_EQ(r.slips.size(), 2u);
  EXPECT_EQ(r.slips[0].wheel, 1);  // renamed from wheel 0
}

TEST(Fused, SameAsReferenceWithGlitches) {
  test::SimOptions o;
  o.duration_s = 12;
  o.seed = 7;
  o.slips = {{6.0, 7.0, 2, 1.0, 4.0}};
  const data::Platform p = test::simPlatform();
  data::EncoderLog log = test::simulate(p, o).log;
  auto tick = [&](size_t k, int i) -> int64_t& { return log.ticks[k * 4 + static_cast<size_t>(i)]; };
  tick(200, 1) = (tick(200, 1) + 20000) % 65536;                // spike
  for (size_t k = 400; k < 450; ++k) tick(k, 2) = tick(399, 2);  // stuck
  for (size_t k = 640; k < 660; ++k) tick(k, 0) = tick(639, 0);  // stuck inside the slip
  log.t_encoder_s[801] = log.t_encoder_s[800];                   // repeated time
  expectSame(p, log, withCovariance(true));
  expectSame(p, log, withCovariance(false));
  EXPECT_GE(robustOdometry(p, log).decoded.glitches.size(), 4u);
}

}  // namespace
}  // namespace omniloc::odometry
