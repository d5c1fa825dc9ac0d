#include "fusion/fused_sim.h"

#include <omniloc/data/metrics.h>
#include <omniloc/fusion/smoother.h>
#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <cstdio>

#include <Eigen/LU>
#include <gtest/gtest.h>

namespace omniloc::fusion {
namespace {

data::EvaluateOptions noAlignment() {
  data::EvaluateOptions e;
  e.alignment = data::Alignment::kNone;  // camera and truth share the world frame
  e.max_diff_s = 0.006;
  return e;
}

TEST(OdometryIncrements, IntegrateBackToTheOdometry) {
  const test::FusedSim f = test::makeFusedSim({});
  ASSERT_EQ(f.increments.size() + 1, f.odo.trajectory.size());
  double max_err = 0;
  mrpt::math::TPose2D p = f.odo.trajectory.T_world_body[0];
  for (size_t k = 0; k < f.increments.size(); ++k) {
    p = odometry::composeArc(p, f.increments[k].xi_body);
    const auto& q = f.odo.trajectory.T_world_body[k + 1];
    max_err = std::max({max_err, std::abs(p.x - q.x), std::abs(p.y - q.y),
                        std::abs(std::remainder(p.phi - q.phi, 2 * M_PI))});
    ASSERT_TRUE(f.increments[k].covariance.allFinite());
    ASSERT_GT(f.increments[k].covariance.determinant(), 0.0) << k;
  }
  EXPECT_LT(max_err, 1e-9);
  // Slip samples are down-weighted: their covariance exceeds every slip-free sample's.
  ASSERT_FALSE(f.odo.slips.empty());
  const size_t in_slip = f.odo.slips[0].first;  // increment index in_slip - 1 ends at sample in_slip
  EXPECT_GT(f.increments[in_slip - 1].covariance.trace(), 50 * f.increments[10].covariance.trace());
}

TEST(ChiSquare, KnownQuantiles) {
  EXPECT_NEAR(chiSquareQuantile(3, 0.999), 16.266, 0.33);  // Wilson-Hilferty: 1.7 % high at dof 3
  EXPECT_NEAR(chiSquareQuantile(3, 0.95), 7.815, 0.08);
  EXPECT_NEAR(chiSquareQuantile(60, 0.005), 35.534, 0.2);
  EXPECT_NEAR(chiSquareQuantile(60, 0.995), 91.952, 0.4);
}

TEST(Smoother, FusedBeatsCameraAndFollowsOdometryThroughDropout) {
  const test::FusedSim f = test::makeFusedSim({});
  const SmootherResult r = smoothTrajectory(f.increments, f.odo.trajectory.t_s[0], f.camera, {f.R});
  const auto cam = data::evaluate(f.sim.truth, test::inliers(f), noAlignment());
  const auto fused = data::evaluate(f.sim.truth, r.fused, noAlignment());
  const auto odo = data::evaluate(f.sim.truth, f.odo.trajectory, noAlignment());
  std::printf("ATE rmse [mm]: camera (inliers) %.3f, fused %.3f, odometry %.3f; rejected %zu of %zu outliers\n",
              1e3 * cam.ate_m.rmse, 1e3 * fused.ate_m.rmse, 1e3 * odo.ate_m.rmse, r.camera_rejected,
              static_cast<size_t>(std::count(f.outlier.begin(), f.outlier.end(), true)));
  EXPECT_LE(fused.ate_m.rmse, cam.ate_m.rmse);
  EXPECT_EQ(r.camera_rejected, static_cast<size_t>(std::count(f.outlier.begin(), f.outlier.end(), true)));
  // Encoder rate output.
  EXPECT_GT(r.fused.size(), f.odo.trajectory.size() - 10);
  for (const auto& P : r.covariance) ASSERT_TRUE(P.allFinite());
  // Between frames and through the 2 s dropout: the fused increments are the odometry's (up to
  // the smoothing correction, far below the camera noise), and the error stays small.
  double max_step_diff = 0, max_err_dropout = 0;
  size_t k0 = 0;
  while (f.odo.trajectory.t_s[k0] < r.fused.t_s[0]) ++k0;
  for (size_t i = 1; i < r.fused.size(); ++i) {
    const size_t k = k0 + i;
    const Eigen::Vector3d d_fused(r.fused.T_world_body[i].x - r.fused.T_world_body[i - 1].x,
                                  r.fused.T_world_body[i].y - r.fused.T_world_body[i - 1].y, 0);
    const Eigen::Vector3d d_odo_body = f.increments[k - 1].xi_body;
    const double t = r.fused.t_s[i];
    ASSERT_NEAR(t, f.odo.trajectory.t_s[k], 1e-12);
    if (t > 12.0 && t < 14.0) {
      const double dd = std::abs(d_fused.norm() - d_odo_body.head<2>().norm());
      max_step_diff = std::max(max_step_diff, dd);
      mrpt::math::TPose2D p;
      ASSERT_TRUE(data::interpolate(f.sim.truth, t, p));
      max_err_dropout = std::max(max_err_dropout, std::hypot(p.x - r.fused.T_world_body[i].x, p.y - r.fused.T_world_body[i].y));
    }
  }
  std::printf("dropout 12-14 s: max |fused step - odometry step| %.2e m, max position error %.3f mm\n",
              max_step_diff, 1e3 * max_err_dropout);
  EXPECT_LT(max_step_diff, 2e-4);  // 10 % of the camera's sigma per 10 ms step
  EXPECT_LT(max_err_dropout, 5e-3);
  // RTS: smoothing never increases the uncertainty; the causal covariance grows through the
  // dropout.
  for (size_t i = 0; i < r.fused.size(); ++i)
    ASSERT_LE(r.covariance[i].trace(), r.filtered_covariance[i].trace() * (1 + 1e-9)) << r.fused.t_s[i];
  size_t i12 = 0, i14 = 0;
  while (r.fused.t_s[i12] < 12.0) ++i12;
  while (r.fused.t_s[i14 + 1] < 14.0) ++i14;
  std::printf("filtered position sigma at 12.0 s %.3f mm, at 14.0 s %.3f mm\n",
              1e3 * std::sqrt(r.filtered_covariance[i12].topLeftCorner<2, 2>().trace()),
              1e3 * std::sqrt(r.filtered_covariance[i14].topLeftCorner<2, 2>().trace()));
  const double var12 = r.filtered_covariance[i12].topLeftCorner<2, 2>().trace();
  const double var14 = r.filtered_covariance[i14].topLeftCorner<2, 2>().trace();
  EXPECT_GT(var14, 1.5 * var12);
}

TEST(Smoother, RejectsBadInput) {
  const test::FusedSim f = test::makeFusedSim({.duration_s = 3.0});
  EXPECT_THROW(smoothTrajectory(f.increments, f.odo.trajectory.t_s[0], f.camera, {f.R, f.R}), std::invalid_argument);
  data::Trajectory bad = f.camera;
  bad.T_world_body[3].x = std::nan("");
  EXPECT_THROW(smoothTrajectory(f.increments, f.odo.trajectory.t_s[0], bad, {f.R}), std::invalid_argument);
  EXPECT_THROW(smoothTrajectory(f.increments, f.odo.trajectory.t_s[0], data::Trajectory{}, {f.R}), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::fusion
