#include "fusion/fused_sim.h"

#include <omniloc/controller/feedback.h>
#include <omniloc/data/metrics.h>
#include <omniloc/fusion/online_estimator.h>

#include <algorithm>
#include <cstdio>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

namespace omniloc::fusion {
namespace {

struct OnlineRun {
  data::Trajectory estimate;                  // at every encoder sample once valid
  std::vector<Eigen::Matrix3d> covariance;
  data::Trajectory lagged;                    // stateAt(t_(k - lag)) queried at t_k
  std::vector<Eigen::Matrix3d> lagged_covariance;
  size_t rejected = 0, accepted = 0, too_late = 0;
};

// Feeds a simulation in arrival order: encoder samples as they come, camera frame i once the
// encoder clock passes t_i + delay_i (delay 0: right after the sample that brackets it).
OnlineRun runOnline(const test::FusedSim& f, double min_delay_s, double max_delay_s, unsigned seed,
              OnlineOptions options = {}, int lag = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(min_delay_s, max_delay_s);
  std::vector<double> arrival(f.camera.size());
  for (size_t i = 0; i < arrival.size(); ++i) arrival[i] = f.camera.t_s[i] + U(rng);
  OnlineEstimator est(options);
  OnlineRun run;
  size_t next = 0;
  // Frames are delivered in capture order (a queue); a frame waits for the ones before it.
  auto deliver = [&](double t_now) {
    while (next < f.camera.size() && arrival[next] <= t_now) {
      const auto& p = f.camera.T_world_body[next];
      est.addCamera(f.camera.t_s[next], {p.x, p.y, p.phi}, f.R);
      ++next;
    }
  };
  const auto& t = f.odo.trajectory.t_s;
  est.addOdometry(t[0], Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  for (size_t k = 1; k < t.size(); ++k) {
    est.addOdometry(t[k], f.increments[k - 1].xi_body, f.increments[k - 1].covariance);
    deliver(t[k]);
    if (est.valid()) {
      const PoseBelief& b = est.estimate();
      run.estimate.push_back(b.t_s, {b.x_world(0), b.x_world(1), b.x_world(2)});
      run.covariance.push_back(b.covariance);
    }
    if (lag > 0 && k >= static_cast<size_t>(lag)) {
      const double t_lag = t[k - static_cast<size_t>(lag)];
      if (const PoseBelief* b = est.stateAt(t_lag)) {
        run.lagged.push_back(t_lag, {b->x_world(0), b->x_world(1), b->x_world(2)});
        run.lagged_covariance.push_back(b->covariance);
      }
    }
  }
  deliver(std::numeric_limits<double>::infinity());  // the frames still in transit
  std::printf("online run: %zu accepted, %zu rejected, %zu resets, %zu too late\n", est.accepted(), est.rejected(),
              est.resets(), est.tooLate());
  run.rejected = est.rejected();
  run.accepted = est.accepted();
  run.too_late = est.tooLate();
  return run;
}

data::EvaluateOptions noAlignment() {
  data::EvaluateOptions e;
  e.alignment = data::Alignment::kNone;
  e.max_diff_s = 0.006;
  return e;
}

TEST(OnlineEstimator, DelayedEqualsOnTime) {
  const test::FusedSim f = test::makeFusedSim({.seed = 3});
  const OnlineRun on_time = runOnline(f, 0.0, 0.0, 1);
  const int lag = 10;  // 0.1 s: by t_k every frame captured before t_(k - lag) has arrived
  const OnlineRun late = runOnline(f, 0.05, 0.1, 2, {}, lag);
  EXPECT_EQ(on_time.rejected, late.rejected);
  EXPECT_EQ(on_time.accepted, late.accepted);
  EXPECT_EQ(late.too_late, 0u);
  EXPECT_GT(on_time.rejected, 0u);
  ASSERT_GT(late.lagged.size(), 2500u);
  size_t j = 0, compared = 0;
  double max_dx = 0, max_dP = 0;
  for (size_t i = 0; i < late.lagged.size(); ++i) {
    while (on_time.estimate.t_s[j] < late.lagged.t_s[i]) ++j;
    ASSERT_EQ(on_time.estimate.t_s[j], late.lagged.t_s[i]);
    const auto& a = on_time.estimate.T_world_body[j];
    const auto& b = late.lagged.T_world_body[i];
    max_dx = std::max({max_dx, std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.phi - b.phi)});
    max_dP = std::max(max_dP, (on_time.covariance[j] - late.lagged_covariance[i]).cwiseAbs().maxCoeff());
    ++compared;
  }
  std::printf("delayed vs on-time over %zu samples: max |dx| %.2e, max |dP| %.2e\n", compared, max_dx, max_dP);
  EXPECT_LT(max_dx, 1e-9);
  EXPECT_LT(max_dP, 1e-12);
  // Not trivially equal: the late filter's newest estimate (frames of the last 50-100 ms missing) differs.
  double max_newest = 0;
  for (size_t i = 0; i < late.estimate.size(); ++i) {
    while (on_time.estimate.t_s[j] > late.estimate.t_s[i] && j > 0) --j;
    while (on_time.estimate.t_s[j] < late.estimate.t_s[i]) ++j;
    max_newest = std::max(max_newest, std::abs(on_time.estimate.T_world_body[j].x - late.estimate.T_world_body[i].x));
  }
  EXPECT_GT(max_newest, 1e-4);
}

TEST(OnlineEstimator, AteFarBelowOdometryNearCamera) {
  const test::FusedSim f = test::makeFusedSim({.seed = 5, .calibrated = false});
  const OnlineRun late = runOnline(f, 0.05, 0.1, 9);
  const auto online = data::evaluate(f.sim.truth, late.estimate, noAlignment());
  const auto odo = data::evaluate(f.sim.truth, f.odo.trajectory, noAlignment());
  const auto cam = data::evaluate(f.sim.truth, test::inliers(f), noAlignment());
  std::printf("uncalibrated radii, 50-100 ms late frames: ATE rmse [mm] online %.3f, camera %.3f, odometry %.3f\n",
              1e3 * online.ate_m.rmse, 1e3 * cam.ate_m.rmse, 1e3 * odo.ate_m.rmse);
  EXPECT_LT(online.ate_m.rmse, 0.1 * odo.ate_m.rmse);
  EXPECT_LT(online.ate_m.rmse, 2.0 * cam.ate_m.rmse);
}

TEST(OnlineEstimator, NeesWithinChiSquareBound) {
  // Monte Carlo over M seeds (independent runs), NEES at 10 fixed times each. A checkpoint
  // above the chi-square(3) 99.9 % quantile is a miss (expected 0.1 %); the pooled NEES of the
  // others must not exceed the chi-square(dof) 99.5 % quantile (not overconfident). The filter
  // is conservative (quantisation noise modelled white per increment): measured pooled NEES per
  // dof 0.69 (244.4 / 354); asserted two-sided around it, so that a covariance inflated or
  // shrunk by a quarter fails.
  const int M = 12;
  const std::vector<double> times = {3, 6, 9, 12.5, 13.5, 16, 19, 21, 24, 27};
  double sum = 0;
  int used = 0, misses = 0;
  const double gate = chiSquareQuantile(3, 0.999);
  for (int m = 0; m < M; ++m) {
    const test::FusedSim f = test::makeFusedSim({.seed = 100u + static_cast<unsigned>(m)});
    const OnlineRun r = runOnline(f, 0.05, 0.1, 200u + static_cast<unsigned>(m));
    for (double t : times) {
      size_t i = 0;
      while (r.estimate.t_s[i] < t) ++i;
      mrpt::math::TPose2D p;
      ASSERT_TRUE(data::interpolate(f.sim.truth, r.estimate.t_s[i], p));
      Eigen::Vector3d e(r.estimate.T_world_body[i].x - p.x, r.estimate.T_world_body[i].y - p.y,
                        std::remainder(r.estimate.T_world_body[i].phi - p.phi, 2 * M_PI));
      const double nees = e.dot(r.covariance[i].inverse() * e);
      if (nees > gate) {
        std::printf("miss: seed %d t %.1f NEES %.1f\n", m, t, nees);
        ++misses;
      } else {
        sum += nees;
        ++used;
      }
    }
  }
  const int dof = 3 * used;
  std::printf("NEES: %d misses of %d; pooled %.1f for %d dof (99 %% interval %.1f .. %.1f)\n", misses,
              M * static_cast<int>(times.size()), sum, dof, chiSquareQuantile(dof, 0.005), chiSquareQuantile(dof, 0.995));
  EXPECT_LE(misses, 2);  // measured 2 (seed 10 at 21 and 24 s)
  EXPECT_LT(sum, chiSquareQuantile(dof, 0.995));
  EXPECT_GT(sum / dof, 0.55);
  EXPECT_LT(sum / dof, 0.85);
}

TEST(OnlineEstimator, DropoutGrowsCovarianceAndSupervisorStops) {
  const test::FusedSim f = test::makeFusedSim({.seed = 6, .calibrated = false, .dropout_start_s = 10.0, .dropout_end_s = 14.0});
  const OnlineRun r = runOnline(f, 0.05, 0.1, 3);
  auto sigma = [&](size_t i) {
    return std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(r.covariance[i].topLeftCorner<2, 2>()).eigenvalues()(1));
  };
  double max_before = 0, at_end = 0;
  size_t i = 0;
  for (; r.estimate.t_s[i] < 10.0; ++i) {}
  max_before = sigma(i - 1);  // just before the dropout
  const size_t i_start = i;
  for (; r.estimate.t_s[i] < 14.0; ++i) {}
  at_end = sigma(i - 1);
  std::printf("position sigma: just before dropout %.3f mm, after 4 s dropout %.3f mm\n", 1e3 * max_before, 1e3 * at_end);
  EXPECT_GT(at_end, 1.5 * max_before);
  // The supervisor reads the estimate: fine before the dropout, stops inside it.
  controller::SupervisorLimits limits;
  limits.max_position_sigma_m = 0.5 * (max_before + at_end);
  limits.max_heading_sigma_rad = 0.05;
  controller::FeedbackSupervisor sup(limits);
  double t_stop = -1;
  for (size_t k = 0; k < r.estimate.size(); ++k) {
    if (r.estimate.t_s[k] < 7.0) continue;  // after the slip at 5 s (there sigma is ~20 mm: it would stop)
    controller::PoseEstimate pe;
    pe.t_s = r.estimate.t_s[k];
    pe.x_world = {r.estimate.T_world_body[k].x, r.estimate.T_world_body[k].y, r.estimate.T_world_body[k].phi};
    pe.covariance = r.covariance[k];
    if (!sup.update(pe.t_s, &pe)) {
      t_stop = sup.stopTime_s();
      EXPECT_EQ(sup.reason(), controller::StopReason::kUncertain);
      break;
    }
  }
  std::printf("supervisor stop at t = %.2f s (dropout 10-14 s)\n", t_stop);
  EXPECT_GT(t_stop, r.estimate.t_s[i_start]);
  EXPECT_LT(t_stop, 14.0);
}

TEST(OnlineEstimator, RejectsBadInputAndTooLateFrames) {
  OnlineEstimator est({.buffer_s = 0.2});
  EXPECT_THROW(OnlineEstimator bad({.buffer_s = 0.0}), std::invalid_argument);
  est.addOdometry(0.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  EXPECT_FALSE(est.valid());
  EXPECT_THROW(est.addOdometry(0.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()), std::invalid_argument);
  EXPECT_THROW(est.addCamera(0.5, Eigen::Vector3d(std::nan(""), 0, 0), Eigen::Matrix3d::Identity()), std::invalid_argument);
  const Eigen::Matrix3d Q = 1e-10 * Eigen::Matrix3d::Identity();
  for (int k = 1; k <= 100; ++k) est.addOdometry(0.01 * k, Eigen::Vector3d(0.001, 0, 0), Q);
  est.addCamera(0.5, Eigen::Vector3d(0, 0, 0), 1e-6 * Eigen::Matrix3d::Identity());  // older than the buffer
  EXPECT_EQ(est.tooLate(), 1u);
  EXPECT_FALSE(est.valid());
  est.addCamera(0.95, Eigen::Vector3d(0.5, 0, 0), 1e-6 * Eigen::Matrix3d::Identity());
  ASSERT_TRUE(est.valid());
  EXPECT_NEAR(est.estimate().x_world(0), 0.505, 1e-9);  // 5 samples of 1 mm after t = 0.95
  est.addCamera(0.97, Eigen::Vector3d(0.9, 0, 0), 1e-6 * Eigen::Matrix3d::Identity());  // 0.38 m off: gated
  EXPECT_EQ(est.rejected(), 1u);
  EXPECT_NEAR(est.estimate().x_world(0), 0.505, 1e-9);
}

}  // namespace
}  // namespace omniloc::fusion
