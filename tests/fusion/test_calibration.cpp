// Calibration against known truth (a simulated recording with a camera-like reference on its
// own clock, and slip) and against the real OptiOdom runs with motion-capture ground truth.

#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/fusion/calibration.h>
#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

#include "support/slip_sim.h"
#include "support/temp_dir.h"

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

// Real robot: calibrated on runs 1-4 with motion capture, dead reckoning from the first
// ground-truth pose (SOURCE.md protocol); the authors' own calibration reaches 0.052558 m.
class RealCalibration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    std::vector<std::filesystem::path> runs;
    for (int i = 1; i <= 4; ++i)
      runs.push_back(test::optiodomDir() / ("080920201205_run-0" + std::to_string(i) + ".csv"));
    for (const auto& f : data::importOptiOdom(runs, test::optiodomDir() / "080920201205_metadata.csv", dir_->path()))
      sets_.push_back(data::loadDataset(f));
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
      const data::Trajectory odo =
          odometry::anchorAt(odometry::deadReckon(data::applyCalibration(d.platform, c), d.encoders),
                             d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
      m = std::max(m, data::evaluate(*d.groundtruth, odo, {data::Alignment::kNone, 0.02, 1.0}).ate_m.max);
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
  for (const auto& [train, test] : splits) {
    const double m = maxError(calibrateOn(train), test);
    std::cout << "[ figure ] train runs " << train[0] + 1 << "," << train[1] + 1 << " test runs " << test[0] + 1
              << "," << test[1] + 1 << ": max position error " << m << " m\n";
    EXPECT_LT(m, 0.1);  // nominal parameters: 0.238 m
  }
}

}  // namespace
}  // namespace omniloc::fusion
