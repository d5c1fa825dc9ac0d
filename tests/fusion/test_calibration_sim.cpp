// Issue 6 acceptance on the simulator's `calibration` recording (48 s, paper-like motions, four
// slip events, video). The ctest fixture fusion_sim (tests/CMakeLists.txt) generates it with
// `omniloc sim --scenario calibration` and runs `omniloc calibrate DIR --tracks-out` (camera
// pose source, the default with video); these tests read its calib.yaml, the camera track it
// used and truth.json.
#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/fusion/smoother.h>
#include <omniloc/odometry/odometry.h>

#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc::fusion {
namespace {

const std::filesystem::path kDir = OMNILOC_FUSION_SIM_DIR;

struct Truth {
  std::vector<double> radii_m;
  double half_base_m, offset_s;
};

Truth readTruth() {
  std::ifstream in(kDir / "recording" / "truth.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  return {j["wheel_radii_m"].get<std::vector<double>>(), j["half_base_m"].get<double>(),
          j["camera_time_offset_s"].get<double>()};
}

// Largest relative radius error.
double worstRadius(const data::Calibration& c, const Truth& t) {
  double worst = 0;
  for (size_t i = 0; i < t.radii_m.size(); ++i) worst = std::max(worst, std::abs(c.wheel_radii_m[i] / t.radii_m[i] - 1));
  return worst;
}

int runCli(const std::string& args) {
  return std::system((std::string(OMNILOC_BINARY) + " " + args + " > /dev/null 2>&1").c_str());
}

TEST(CalibrationSim, CameraCalibrationWithinToleranceAndThreeSigma) {
  const Truth t = readTruth();
  const data::Calibration c = data::readCalibration(kDir / "calib.yaml");
  ASSERT_EQ(c.wheel_radii_m.size(), 4u);
  ASSERT_EQ(c.wheel_radii_sigma_m.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE("wheel " + std::to_string(i + 1));
    const double err = c.wheel_radii_m[i] - t.radii_m[i];
    EXPECT_LT(std::abs(err / t.radii_m[i]), 3.2e-4);  // README table: at most 0.025 % measured
    EXPECT_GT(c.wheel_radii_sigma_m[i], 0);
    EXPECT_LT(std::abs(err), 3 * c.wheel_radii_sigma_m[i]);
    std::printf("[calib-sim] wheel %zu radius %.6f m (truth %.6f): %+.4f %%, %.2f sigma\n", i + 1, c.wheel_radii_m[i],
                t.radii_m[i], 100 * err / t.radii_m[i], err / c.wheel_radii_sigma_m[i]);
  }
  ASSERT_TRUE(c.half_base_sigma_m);
  const double hb = c.half_base_m - t.half_base_m;
  EXPECT_LT(std::abs(hb / t.half_base_m), 2.3e-4);  // 0.018 % measured
  EXPECT_GT(*c.half_base_sigma_m, 0);
  EXPECT_LT(std::abs(hb), 3 * *c.half_base_sigma_m);
  ASSERT_TRUE(c.camera_time_offset_s && c.camera_time_offset_sigma_s);
  const double dt = *c.camera_time_offset_s - t.offset_s;
  EXPECT_LT(std::abs(dt), 0.16e-3);  // 0.118 ms measured
  EXPECT_GT(*c.camera_time_offset_sigma_s, 0);
  EXPECT_LT(std::abs(dt), 3 * *c.camera_time_offset_sigma_s);
  std::printf("[calib-sim] half base %.6f m (truth %.6f): %+.4f %%, %.2f sigma; camera offset %.6f s (truth %.6f): "
              "%+.3f ms, %.2f sigma\n", c.half_base_m, t.half_base_m, 100 * hb / t.half_base_m,
              hb / *c.half_base_sigma_m, *c.camera_time_offset_s, t.offset_s, 1e3 * dt,
              dt / *c.camera_time_offset_sigma_s);
}

// Fused trajectory (robust odometry with the calibration + the camera track the calibration
// used, shifted by the calibrated offset, RTS smoother) against groundtruth.tum, no alignment.
TEST(CalibrationSim, FusedAteAtOrBelowCamera) {
  const data::Dataset d = data::loadDataset(kDir / "recording");
  ASSERT_TRUE(d.groundtruth);
  const data::Calibration c = data::readCalibration(kDir / "calib.yaml");
  const data::Platform platform = data::applyCalibration(d.platform, c);
  data::Trajectory camera = data::readTum(kDir / "tracks" / "recording.tum");
  for (double& t : camera.t_s) t += *c.camera_time_offset_s;
  const odometry::OdometryResult odo = odometry::robustOdometry(platform, d.encoders);
  ASSERT_EQ(odo.slips.size(), 4u);
  const double s = 3e-4;  // replay's default camera sigma (xy [m], phi [rad])
  const Eigen::Matrix3d R = Eigen::Vector3d(s * s, s * s, s * s).asDiagonal();
  const SmootherResult f = smoothTrajectory(odometryIncrements(platform, odo), odo.trajectory.t_s.front(), camera, {R});
  const data::EvaluateOptions eo{data::Alignment::kNone, 0.02, 1.0};
  const data::EvaluationResult cam = data::evaluate(*d.groundtruth, camera, eo);
  const data::EvaluationResult fused = data::evaluate(*d.groundtruth, f.fused, eo);
  EXPECT_GT(fused.matched, 9000u);
  EXPECT_LE(fused.ate_m.rmse, cam.ate_m.rmse);
  EXPECT_LE(fused.ate_m.max, cam.ate_m.max);
  EXPECT_EQ(f.camera_rejected, 0u);
  std::printf("[calib-sim] ATE rmse / max [mm]: camera %.3f / %.3f (%zu poses), fused %.3f / %.3f (%zu poses); "
              "%zu frames used, %zu gated\n", 1e3 * cam.ate_m.rmse, 1e3 * cam.ate_m.max, cam.matched,
              1e3 * fused.ate_m.rmse, 1e3 * fused.ate_m.max, fused.matched, f.camera_used, f.camera_rejected);

  // Slip treated as white noise (the leave-one-out spread per increment, not held over the
  // interval): the camera frames inside the misattributed slip are gated and the fused error grows.
  IncrementOptions white;
  white.slip_systematic = false;
  const SmootherResult fw = smoothTrajectory(odometryIncrements(platform, odo, white), odo.trajectory.t_s.front(), camera, {R});
  const data::EvaluationResult fwe = data::evaluate(*d.groundtruth, fw.fused, eo);
  EXPECT_GT(fwe.ate_m.max, 2 * fused.ate_m.max);
  std::printf("[calib-sim] slip spread as white noise: fused ATE rmse / max %.3f / %.3f mm, %zu frames gated\n",
              1e3 * fwe.ate_m.rmse, 1e3 * fwe.ate_m.max, fw.camera_rejected);
}

// Slip handling is what keeps the radii within tolerance: with the detected intervals excluded
// every radius is within 0.05 %; with slip kept in and plain least squares some radius is not.
// Motion-capture reference (no tracking needed), the default trajectory objective, radii and half
// base only (the wheel-travel terms absorb part of the slip the detector leaves: the reverse
// radii come out up to 0.18 % apart on this recording, docs/calibration-cv.md).
TEST(CalibrationSim, SlipHandlingIsNeeded) {
  const Truth t = readTruth();
  test::TempDir tmp;
  const std::string base =
      "calibrate " + (kDir / "recording").string() + " --pose-source groundtruth --terms none --out ";
  ASSERT_EQ(runCli(base + (tmp.path() / "handled.yaml").string() + " --slip exclude"), 0);
  ASSERT_EQ(runCli(base + (tmp.path() / "none.yaml").string() + " --slip keep --robust-scale 0"), 0);
  const data::Calibration handled = data::readCalibration(tmp.path() / "handled.yaml");
  const data::Calibration none = data::readCalibration(tmp.path() / "none.yaml");
  // Measured: 0.0169 % handled, 0.7101 % without (README).
  EXPECT_LT(worstRadius(handled, t), 2.2e-4);
  EXPECT_GT(worstRadius(none, t), 5e-3);
  EXPECT_LT(std::abs(handled.half_base_m / t.half_base_m - 1), 1e-3);
  std::printf("[calib-sim] worst radius error: slip handled %.4f %%, no slip handling %.4f %%\n",
              100 * worstRadius(handled, t), 100 * worstRadius(none, t));
}

}  // namespace
}  // namespace omniloc::fusion
