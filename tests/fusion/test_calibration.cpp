// Calibration against known truth (a simulated recording with a camera-like reference on its
// own clock, and slip) and against the real OptiOdom runs with motion-capture ground truth.

#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/fusion/calibration.h>
#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <iostream>
#include <random>

#include <gtest/gtest.h>

#include "support/slip_sim.h"
#include "support/optiodom_runs.h"

namespace omniloc::fusion {
namespace {

constexpr double kTrueHalfBase = 0.2513;  // nominal 0.25
constexpr double kTrueOffset = 0.0237;    // t_encoder = t_camera + offset

struct Recording {
  test::SimLog sim;
  data::Trajectory camera;  // camera clock, noisy
};

// 48 s at 1 kHz, four wheel spins of 1.5 rad (one per wheel); camera at 30 Hz with 0.1 mm /
// 0.01 deg noise on its own clock.
Recording makeRecording(bool with_slip, double yaw_rate = 0.4) {
  data::Platform truth = test::simPlatform();
  truth.half_base_m = kTrueHalfBase;
  test::SimOptions o;
  o.duration_s = 48;
  o.rate_hz = 1000;
  o.substeps = 2;
  o.radius_sigma = 0.004;
  o.yaw_rate_rad_s = yaw_rate;
  o.seed = 21;
  if (with_slip)
    for (int w = 0; w < 4; ++w) o.slips.push_back({6.0 + 10.0 * w, 6.3 + 10.0 * w, w, 1.0, 5.0});
  Recording r{test::simulate(truth, o), {}};
  std::mt19937 rng(4);
  std::normal_distribution<double> N(0.0, 1.0);
  for (double t_cam = 0.05; t_cam + kTrueOffset < o.duration_s - 0.05; t_cam += 1.0 / 30) {
    mrpt::math::TPose2D p;
    EXPECT_TRUE(data::interpolate(r.sim.truth, t_cam + kTrueOffset, p));
    p.x += 1e-4 * N(rng);
    p.y += 1e-4 * N(rng);
    p.phi += 0.01 * M_PI / 180 * N(rng);
    r.camera.push_back(t_cam, p);
  }
  return r;
}

CalibrationResult run(const Recording& r, const CalibrationOptions& opts) {
  CalibrationRecording rec;
  rec.name = "sim";
  rec.encoders = &r.sim.log;
  rec.reference = r.camera;
  rec.estimate_time_offset = true;
  return calibrate(test::simPlatform(), {rec}, opts);
}

void expectTruth(const Recording& r, const CalibrationResult& res) {
  const data::Calibration& c = res.calibration;
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE("wheel " + std::to_string(i + 1));
    EXPECT_LT(std::abs(c.wheel_radii_m[i] / r.sim.radius_m[i] - 1), 0.0005);
    EXPECT_LT(std::abs(c.wheel_radii_m[i] - r.sim.radius_m[i]), 3 * c.wheel_radii_sigma_m[i]);
    EXPECT_GT(c.wheel_radii_sigma_m[i], 0);
  }
  EXPECT_LT(std::abs(c.half_base_m / kTrueHalfBase - 1), 0.001);
  EXPECT_LT(std::abs(c.half_base_m - kTrueHalfBase), 3 * *c.half_base_sigma_m);
  ASSERT_TRUE(c.camera_time_offset_s);
  EXPECT_LT(std::abs(*c.camera_time_offset_s - kTrueOffset), 0.001);
  EXPECT_LT(std::abs(*c.camera_time_offset_s - kTrueOffset), 3 * *c.camera_time_offset_sigma_s);
}

TEST(Calibration, RecoversTruthFromSimulatedCameraRecording) {
  const Recording r = makeRecording(false);
  const CalibrationResult res = run(r, {});
  EXPECT_TRUE(res.converged);
  EXPECT_TRUE(res.warnings.empty()) << res.warnings.front();
  expectTruth(r, res);
}

// Slip handling is the robust stage: without it the four wheel spins bias the radii.
TEST(Calibration, SlipDoesNotBiasAndFailsWithoutSlipHandling) {
  const Recording r = makeRecording(true);
  const CalibrationResult res = run(r, {});
  expectTruth(r, res);

  CalibrationOptions plain;
  plain.robust_scale = 0;
  const CalibrationResult biased = run(r, plain);
  double worst = 0;
  for (size_t i = 0; i < 4; ++i)
    worst = std::max(worst, std::abs(biased.calibration.wheel_radii_m[i] / r.sim.radius_m[i] - 1));
  EXPECT_GT(worst, 0.0005) << "plain least squares should be biased by the slip";

  // Excluding the known slip intervals instead of the robust loss also works.
  CalibrationRecording rec{"sim", &r.sim.log, r.camera, true, 0.0, {}};
  for (int w = 0; w < 4; ++w) rec.excluded.push_back({6.0 + 10.0 * w, 6.3 + 10.0 * w});
  const CalibrationResult excluded = calibrate(test::simPlatform(), {rec}, plain);
  EXPECT_EQ(excluded.segments_excluded, 4);  // each 0.3 s spin lies inside one 1 s segment
  expectTruth(r, excluded);
}

TEST(Calibration, WarnsAndHoldsHalfBaseWithoutRotation) {
  const Recording r = makeRecording(false, 0.0);
  const CalibrationResult res = run(r, {});
  ASSERT_FALSE(res.warnings.empty());
  EXPECT_NE(res.warnings.front().find("half base not observable"), std::string::npos) << res.warnings.front();
  EXPECT_EQ(res.calibration.half_base_m, 0.25);
  EXPECT_EQ(*res.calibration.half_base_sigma_m, 0.0);
  for (size_t i = 0; i < 4; ++i)
    EXPECT_LT(std::abs(res.calibration.wheel_radii_m[i] / r.sim.radius_m[i] - 1), 0.0005);
}

// Wheel-travel terms against known truth. Raw counts of a piecewise path at 100 Hz (straight
// along x and along y both ways, turns in place both ways, arcs both ways along x and y; the
// wheels reverse); the reference is the dead reckoning of the same counts under a platform
// with known radii, half base, reverse radii, reference offset and motion terms (the model's
// own forward map, odometry/travel_model.h). calibrate() from the nominal platform must
// recover them.
struct TravelTruth {
  data::Platform nominal;
  data::Calibration truth;
  data::EncoderLog log;
  data::Trajectory reference;
};

TravelTruth makeTravelTruth() {
  TravelTruth r;
  r.nominal = data::optiOdomPlatform({"omni4", {0.2, 0.2}, {0.06, 0.06, 0.06, 0.06}});
  r.nominal.encoder_counts_per_rev = 1e6;  // fine counts: the test is of the model, not of quantisation
  data::Calibration& c = r.truth;
  c.wheel_radii_m = {0.0321, 0.0318, 0.0324, 0.0316};
  c.half_base_m = 0.207;
  c.roller_angle_scale = 1.03;
  c.wheel_radii_reverse_m = {0.0327, 0.0309, 0.0324, 0.0320};
  c.reference_offset_m = Eigen::Vector2d(0.012, -0.008);
  data::MotionTerms m;
  m.omega0_rad_s = 0.01;
  m.translation_while_rotating = -0.06;
  m.rotation_while_translating = -0.03;
  m.rotation_anisotropy = 0.012;
  c.motion = m;
  // Body twist (vx, vy, w) per 4 s leg, 1 s smooth ramps between legs.
  const std::vector<Eigen::Vector3d> legs = {
      {0.2, 0, 0},   {0, 0, 0.8},    {0, 0.2, 0},    {0, 0, -0.8},   {0.15, 0, 0.4}, {0.15, 0, -0.4},
      {0, 0.15, 0.4}, {0, 0.15, -0.4}, {-0.2, 0, 0}, {0, -0.2, 0}, {-0.15, 0, 0.4}, {0, -0.15, -0.4}};
  const Eigen::MatrixX3d J = data::wheelJacobian(r.nominal.layout());
  const double dt = 0.01, q = r.nominal.radPerCount();
  r.log.wheel_count = 4;
  Eigen::Vector4d angle = Eigen::Vector4d::Zero();
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  double t = 0;
  auto emit = [&](const Eigen::Vector3d& v) {
    angle += J * (v * dt);
    r.log.t_encoder_s.push_back(t);
    for (int i = 0; i < 4; ++i) r.log.ticks.push_back(static_cast<int64_t>(std::floor(angle(i) / q)));
    t += dt;
  };
  emit(prev);
  for (const Eigen::Vector3d& leg : legs) {
    for (int k = 0; k < 100; ++k) {
      const double u = (k + 1) / 100.0, s = u * u * (3 - 2 * u);
      emit(prev + s * (leg - prev));
    }
    for (int k = 0; k < 400; ++k) emit(leg);
    prev = leg;
  }
  r.reference = odometry::deadReckon(data::applyCalibration(r.nominal, c), r.log);
  return r;
}

TEST(Calibration, RecoversWheelTravelTermsFromKnownTruth) {
  const TravelTruth r = makeTravelTruth();
  CalibrationRecording rec;
  rec.name = "travel";
  rec.encoders = &r.log;
  rec.reference = r.reference;
  CalibrationOptions o;
  o.objective = Objective::kTrajectory;
  o.segment_s = 0.1;
  o.estimate_reference_offset = o.estimate_reverse_radii = o.estimate_motion_terms = o.estimate_motion_anisotropy = true;
  o.motion_shape.omega0_rad_s = 0.01;
  const CalibrationResult res = calibrate(r.nominal, {rec}, o);
  EXPECT_TRUE(res.warnings.empty()) << res.warnings.front();
  const data::Calibration& c = res.calibration;
  std::cout << formatSummary(r.nominal, res);
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE("wheel " + std::to_string(i + 1));
    EXPECT_NEAR(c.wheel_radii_m[i], r.truth.wheel_radii_m[i], 3e-6);  // 0.01 %; measured <= 1.2e-6
    ASSERT_EQ(c.wheel_radii_reverse_m.size(), 4u);
    EXPECT_NEAR(c.wheel_radii_reverse_m[i], r.truth.wheel_radii_reverse_m[i], 3e-6);
  }
  EXPECT_NEAR(c.half_base_m, r.truth.half_base_m, 1e-5);
  ASSERT_TRUE(c.roller_angle_scale && c.reference_offset_m && c.motion);
  EXPECT_NEAR(*c.roller_angle_scale, *r.truth.roller_angle_scale, 1e-4);
  EXPECT_NEAR(c.reference_offset_m->x(), r.truth.reference_offset_m->x(), 1e-5);
  EXPECT_NEAR(c.reference_offset_m->y(), r.truth.reference_offset_m->y(), 1e-5);
  EXPECT_NEAR(c.motion->translation_while_rotating, r.truth.motion->translation_while_rotating, 1e-4);
  EXPECT_NEAR(c.motion->rotation_while_translating, r.truth.motion->rotation_while_translating, 1e-4);
  EXPECT_NEAR(c.motion->rotation_anisotropy, r.truth.motion->rotation_anisotropy, 1e-4);
  // Without the terms the same recording leaves a large dead-reckoning error.
  const data::Platform fitted = data::applyCalibration(r.nominal, c);
  auto maxError = [&](const data::Platform& p) {
    return data::evaluate(r.reference, odometry::deadReckon(p, r.log), {data::Alignment::kNone, 0.02, 1.0}).ate_m.max;
  };
  o.estimate_reference_offset = o.estimate_reverse_radii = o.estimate_motion_terms = o.estimate_motion_anisotropy = false;
  const double rigid = maxError(data::applyCalibration(r.nominal, calibrate(r.nominal, {rec}, o).calibration));
  std::cout << "[ figure ] known-truth travel terms: max error fitted " << maxError(fitted) << " m, rigid model "
            << rigid << " m\n";
  EXPECT_LT(maxError(fitted), 3e-5);  // measured 1.2e-5 m
  EXPECT_GT(rigid, 0.02);             // measured 0.023 m
}

// Real robot: calibrated on runs 1-4 with motion capture, dead reckoning from the first
// ground-truth pose (SOURCE.md protocol); the authors' own calibration reaches 0.052558 m.
class RealCalibration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    for (const auto& f : test::importOptiOdomRuns(dir_->path())) sets_.push_back(data::loadDataset(f));
  }
  static void TearDownTestSuite() { delete dir_; }

  static data::Calibration calibrateOn(const std::vector<int>& runs) {
    std::vector<CalibrationRecording> recs;
    for (int i : runs) {
      CalibrationRecording r;
      r.name = sets_[static_cast<size_t>(i)].folder.string();
      r.encoders = &sets_[static_cast<size_t>(i)].encoders;
      r.reference = *sets_[static_cast<size_t>(i)].groundtruth;
      recs.push_back(std::move(r));
    }
    CalibrationOptions o;
    o.segment_s = 20;
    o.stride_s = 1;
    o.robust_scale = 0;
    return calibrate(sets_[0].platform, recs, o).calibration;
  }
  static double maxError(const data::Calibration& c, const std::vector<int>& runs) {
    double m = 0;
    for (int i : runs) {
      const data::Dataset& d = sets_[static_cast<size_t>(i)];
      m = std::max(m, test::scoreDeadReckoning(d, odometry::deadReckon(data::applyCalibration(d.platform, c), d.encoders))
                          .ate_m.max);
    }
    return m;
  }
  static test::TempDir* dir_;
  static std::vector<data::Dataset> sets_;
};
test::TempDir* RealCalibration::dir_ = nullptr;
std::vector<data::Dataset> RealCalibration::sets_;

TEST_F(RealCalibration, BeatsAuthorsCalibrationOnAllRuns) {
  const data::Calibration c = calibrateOn({0, 1, 2, 3});
  const double m = maxError(c, {0, 1, 2, 3});
  std::cout << "[ figure ] calibrated on runs 1-4, max position error over runs 1-4: " << m << " m\n";
  EXPECT_LE(m, 0.048);
}

TEST_F(RealCalibration, CrossValidated) {
  const std::vector<std::pair<std::vector<int>, std::vector<int>>> splits = {
      {{0, 2}, {1, 3}}, {{1, 3}, {0, 2}}, {{0, 1}, {2, 3}}, {{2, 3}, {0, 1}}};
  const double measured[] = {0.0547, 0.0565, 0.0925, 0.0910};  // m; nominal parameters: 0.238 m
  for (size_t k = 0; k < splits.size(); ++k) {
    const auto& [train, test] = splits[k];
    const double m = maxError(calibrateOn(train), test);
    std::cout << "[ figure ] train runs " << train[0] + 1 << "," << train[1] + 1 << " test runs " << test[0] + 1
              << "," << test[1] + 1 << ": max position error " << m << " m\n";
    EXPECT_LT(m, 1.15 * measured[k]);
  }
}

}  // namespace
}  // namespace omniloc::fusion
