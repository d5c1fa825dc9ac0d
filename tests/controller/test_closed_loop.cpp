#include <omniloc/controller/feedback.h>
#include <omniloc/controller/position_control.h>
#include <omniloc/controller/statics.h>
#include <omniloc/controller/torque_control.h>
#include <omniloc/controller/trajectory.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include <gtest/gtest.h>

#include "controller/rigid_plant.h"

namespace omniloc::controller {
namespace {

constexpr double kDt = 0.001;
const ForceGains kGains{{45.0, 45.0, 1.8}, {1800.0, 1800.0, 72.0}, {540.0, 540.0, 21.6}};

// Torque control (Eq. (6) + (11)) on the ideal plant from a 1 cm / 5 mrad initial error: the
// feedback removes it and all allocations move the rigid platform identically (the null-space
// torques are internal).
TEST(ClosedLoop, TorqueControlTracksExp2OnIdealPlant) {
  const Path path = paperExp2();
  Suspension s;
  s.weight_N = 450.0;
  s.p_com_body_m = Eigen::Vector2d(0.05, -0.02);
  s.floor_height_m = Eigen::Vector4d(0.003, 0, 0, 0);
  const Eigen::Vector4d N = wheelNormalLoads(data::paperLayout(0.1, 0.25), s).normal_N;
  std::vector<Eigen::Vector3d> finals;
  for (Allocation a : {Allocation::kLeastNorm, Allocation::kPaper, Allocation::kMinMax}) {
    TorqueController ctrl(data::paperLayout(0.1, 0.25), {kGains, a, 0.5, 5.0});
    ctrl.setNormalLoads(N);
    testing::RigidPlant plant;
    plant.x = Eigen::Vector3d(0.01, 0.0, -0.005);
    double max_error_late = 0.0;
    const int steps = static_cast<int>((path.duration_s() + 2.0) / kDt);
    for (int k = 0; k < steps; ++k) {
      const ReferenceSample ref = path.sample(k * kDt);
      if (k * kDt > 1.0)
        max_error_late = std::max(max_error_late, (ref.x_world - plant.x).head<2>().norm());
      plant.step(ctrl.step(ref, plant.x, plant.xd).tau_Nm, kDt);
    }
    EXPECT_LT((plant.x - path.end()).norm(), 1e-8) << allocationName(a);
    EXPECT_LT(max_error_late, 2e-4) << allocationName(a);
    finals.push_back(plant.x);
  }
  EXPECT_LT((finals[1] - finals[0]).norm(), 1e-9);
  EXPECT_LT((finals[2] - finals[0]).norm(), 1e-9);
}

// Position control (Eq. (3) + (4)) with a 20:1 gear on the ideal plant: motor torques g * tau
// at the wheels; the paper's experiment 1 ends on target.
TEST(ClosedLoop, PositionControlTracksExp1OnIdealPlant) {
  const Path path = paperExp1();
  data::Platform platform;
  platform.wheel_radius_m = 0.1;
  platform.half_base_m = 0.25;
  platform.gear_ratio = 20.0;
  // g^2 J^T J kp = diag(18000, 18000, 2250): about 20 rad/s in translation.
  PositionController ctrl(platform, {0.225, 0.0225, 0.5, 2.0, 0.05});
  testing::RigidPlant plant;
  double max_error = 0.0;
  const int steps = static_cast<int>((path.duration_s() + 2.0) / kDt);
  for (int k = 0; k < steps; ++k) {
    const ReferenceSample ref = path.sample(k * kDt);
    max_error = std::max(max_error, (ref.x_world - plant.x).head<2>().norm());
    const Eigen::VectorXd tau_motor =
        ctrl.update(ref.x_world, ref.xd_world, plant.x, plant.xd, kDt);
    plant.step(platform.gear_ratio * Eigen::Vector4d(tau_motor), kDt);
  }
  EXPECT_LT((plant.x - path.end()).norm(), 1e-5);
  EXPECT_LT(max_error, 1.5e-3);
}

PoseEstimate estimate(double t, double sigma_m) {
  PoseEstimate e;
  e.t_s = t;
  e.covariance = Eigen::Vector3d(sigma_m * sigma_m, 0.5 * sigma_m * sigma_m, 1e-4).asDiagonal();
  return e;
}

TEST(FeedbackSupervisor, StopsOnStaleUncertainOrInvalidAndLatches) {
  const SupervisorLimits limits{0.05, 0.01, 0.05};
  FeedbackSupervisor sup(limits);
  EXPECT_FALSE(sup.update(0.0, nullptr));
  EXPECT_EQ(sup.reason(), StopReason::kStale);
  sup.reset();
  PoseEstimate e = estimate(1.0, 0.005);
  EXPECT_TRUE(sup.update(1.04, &e));
  EXPECT_FALSE(sup.update(1.06, &e));  // 60 ms old
  EXPECT_EQ(sup.reason(), StopReason::kStale);
  EXPECT_EQ(sup.stopTime_s(), 1.06);
  e.t_s = 1.06;
  EXPECT_FALSE(sup.update(1.06, &e));  // latched
  sup.reset();
  EXPECT_TRUE(sup.update(1.06, &e));
  // The largest xy eigenvalue counts, also for a correlated covariance.
  e.covariance.topLeftCorner<2, 2>() << 0.6e-4, 0.5e-4, 0.5e-4, 0.6e-4;  // eigenvalues 1.1e-4, 1e-5
  EXPECT_FALSE(sup.update(1.06, &e));
  EXPECT_EQ(sup.reason(), StopReason::kUncertain);
  sup.reset();
  e = estimate(1.0, 0.005);
  e.covariance(2, 2) = 0.06 * 0.06;
  EXPECT_FALSE(sup.update(1.0, &e));
  EXPECT_EQ(sup.reason(), StopReason::kUncertain);
  sup.reset();
  e = estimate(1.0, 0.005);
  e.x_world.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(sup.update(1.0, &e));
  EXPECT_EQ(sup.reason(), StopReason::kInvalid);
  sup.reset();
  e = estimate(2.0, 0.005);  // from the future
  EXPECT_FALSE(sup.update(1.0, &e));
  EXPECT_EQ(sup.reason(), StopReason::kInvalid);
  sup.reset();
  e = estimate(1.0, 0.005);
  e.covariance(0, 1) = 1e-5;  // not symmetric
  EXPECT_FALSE(sup.update(1.0, &e));
  EXPECT_EQ(sup.reason(), StopReason::kInvalid);
  EXPECT_THROW(FeedbackSupervisor({0.0, 0.01, 0.05}), std::invalid_argument);
  EXPECT_THROW(brakeTorques(Eigen::Vector4d::Ones(), -1.0, 1.0), std::invalid_argument);
  EXPECT_EQ(brakeTorques(Eigen::Vector4d(1, -1, 10, 0), 0.5, 2.0),
            Eigen::Vector4d(-0.5, 0.5, -2, 0));
}

// Camera dropout at 2 s: the estimate's sigma grows 1 mm + 7 mm/s; the loop keeps tracking on
// it until sigma exceeds 1 cm (t = 3.286 s), then brakes on the encoders to rest. Estimates
// stopping altogether (last at 1.99 s) trip the 45.5 ms watchdog at 2.036 s.
TEST(ClosedLoop, DropoutStopsSafely) {
  const Path path = paperExp2();
  for (bool estimates_stop : {false, true}) {
    TorqueController ctrl(data::paperLayout(0.1, 0.25), {kGains, Allocation::kLeastNorm, 0.5, 5.0});
    FeedbackSupervisor sup({0.0455, 0.01, 0.05});
    testing::RigidPlant plant;
    PoseEstimate latest;
    bool have = false;
    for (int k = 0; k < 7000; ++k) {
      const double t = k * kDt;
      if (k % 10 == 0 && !(estimates_stop && t >= 2.0)) {  // 100 Hz estimates
        latest = estimate(t, t < 2.0 ? 0.001 : 0.001 + 0.007 * (t - 2.0));
        latest.x_world = plant.x;
        latest.xd_world = plant.xd;
        have = true;
      }
      const bool ok = sup.update(t, have ? &latest : nullptr);
      const Eigen::Vector4d tau =
          ok ? ctrl.step(path.sample(t), latest.x_world, latest.xd_world).tau_Nm
             : brakeTorques(plant.wheelRates(), 2.0, 3.0);
      plant.step(tau, kDt);
    }
    ASSERT_TRUE(sup.stopped());
    if (estimates_stop) {
      EXPECT_EQ(sup.reason(), StopReason::kStale);
      EXPECT_NEAR(sup.stopTime_s(), 2.036, 1e-9);
    } else {
      EXPECT_EQ(sup.reason(), StopReason::kUncertain);
      EXPECT_NEAR(sup.stopTime_s(), 3.29, 1e-9);  // first estimate with sigma > 1 cm
    }
    EXPECT_LT(plant.xd.norm(), 1e-6);
    EXPECT_GT((plant.x - path.end()).head<2>().norm(), 0.1);  // stopped well short of the goal
  }
}

}  // namespace
}  // namespace omniloc::controller
