// fusion::odometryIncrements against its copy before the fold into odometry/twist_solver.h
// (support/legacy_fusion.h): the same increments and, to rounding, the same covariances on the
// bundled real runs and on simulated logs with slip and glitches.

#include <omniloc/data/dataset.h>
#include <omniloc/fusion/online_estimator.h>

#include <algorithm>
#include <cstdio>

#include <gtest/gtest.h>

#include "support/legacy_fusion.h"
#include "support/optiodom_runs.h"
#include "support/slip_sim.h"

namespace omniloc::fusion {
namespace {

// Max relative covariance difference; the increments must agree exactly.
double expectSame(const data::Platform& p, const odometry::OdometryResult& odo, const IncrementOptions& o) {
  const std::vector<OdometryIncrement> now = odometryIncrements(p, odo, o);
  const std::vector<OdometryIncrement> old = test::legacy::odometryIncrements(p, odo, o);
  EXPECT_EQ(now.size(), old.size());
  double worst = 0;
  for (size_t k = 0; k < std::min(now.size(), old.size()); ++k) {
    EXPECT_EQ(now[k].t_s, old[k].t_s);
    EXPECT_EQ(now[k].xi_body, old[k].xi_body);
    worst = std::max(worst, (now[k].covariance - old[k].covariance).cwiseAbs().maxCoeff() /
                                std::max(1e-300, old[k].covariance.cwiseAbs().maxCoeff()));
  }
  EXPECT_LE(worst, 1e-12);
  return worst;
}

IncrementOptions options(double radius_sigma, bool systematic) {
  IncrementOptions o;
  o.radius_sigma = radius_sigma;
  o.slip_systematic = systematic;
  return o;
}

TEST(IncrementsFold, SameAsBeforeOnRealRuns) {
  test::TempDir dir;
  double worst = 0;
  size_t slips = 0;
  for (const auto& folder : test::importOptiOdomRuns(dir.path())) {
    SCOPED_TRACE(folder.string());
    const data::Dataset d = data::loadDataset(folder);
    const odometry::OdometryResult odo = odometry::robustOdometry(d.platform, d.encoders);
    slips += odo.slips.size();
    worst = std::max(worst, expectSame(d.platform, odo, options(5e-4, true)));
    worst = std::max(worst, expectSame(d.platform, odo, options(0.03, false)));
  }
  EXPECT_GT(slips, 0u);  // the slip branch (leave-one-out spread) is covered
  std::printf("real runs, %zu slip intervals: max relative covariance difference %.3g\n", slips, worst);
}

TEST(IncrementsFold, SameAsBeforeOnSimulatedSlipAndGlitches) {
  test::SimOptions so;
  so.seed = 7;
  so.duration_s = 30;
  so.slips = {{6.0, 7.0, 2, 1.0, 4.0}, {15.0, 16.0, 1, 0.4, 0.0}};
  const data::Platform p = test::simPlatform();
  data::EncoderLog log = test::simulate(p, so).log;
  auto tick = [&](size_t k, int i) -> int64_t& { return log.ticks[k * 4 + static_cast<size_t>(i)]; };
  tick(200, 1) = (tick(200, 1) + 20000) % 65536;                // spike
  for (size_t k = 400; k < 450; ++k) tick(k, 2) = tick(399, 2);  // stuck
  for (size_t k = 640; k < 660; ++k) tick(k, 0) = tick(639, 0);  // stuck inside the slip
  const odometry::OdometryResult odo = odometry::robustOdometry(p, log);
  EXPECT_GE(odo.decoded.glitches.size(), 2u);
  EXPECT_GE(odo.slips.size(), 2u);
  const double worst = std::max(expectSame(p, odo, options(5e-4, true)), expectSame(p, odo, options(0.03, false)));
  std::printf("simulated, %zu glitches, %zu slips: max relative covariance difference %.3g\n",
              odo.decoded.glitches.size(), odo.slips.size(), worst);
}

}  // namespace
}  // namespace omniloc::fusion
