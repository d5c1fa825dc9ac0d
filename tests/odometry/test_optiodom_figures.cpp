// Acceptance: the published figures of the OptiOdom square runs (data/examples/
// optiodom-omni4-square/SOURCE.md), reproduced by dead reckoning from the first ground-truth
// pose on the bundled real data.

#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/optiodom_runs.h"

namespace omniloc {
namespace {

class OptiOdomFigures : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    folders_ = test::importOptiOdomRuns(dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }

  static data::EvaluationResult deadReckoning(int run, const data::EvaluateOptions& opts,
                                              const data::Calibration* calib = nullptr) {
    const data::Dataset d = data::loadDataset(folders_[static_cast<size_t>(run)]);
    const data::Platform p = calib ? data::applyCalibration(d.platform, *calib) : d.platform;
    return test::scoreDeadReckoning(d, odometry::deadReckon(p, d.encoders), opts.alignment);
  }

  static test::TempDir* dir_;
  static std::vector<std::filesystem::path> folders_;
};
test::TempDir* OptiOdomFigures::dir_ = nullptr;
std::vector<std::filesystem::path> OptiOdomFigures::folders_;

TEST_F(OptiOdomFigures, NominalDeadReckoningMaxErrors) {
  double max_pos = 0, max_head = 0;
  for (int run = 0; run < 4; ++run) {
    const auto r = deadReckoning(run, {data::Alignment::kNone, 0.02, 1.0});
    EXPECT_EQ(r.matched, r.reference_poses);
    max_pos = std::max(max_pos, r.ate_m.max);
    max_head = std::max(max_head, r.heading_deg.max);
  }
  EXPECT_NEAR(max_pos, 0.238466, 0.0005);
  EXPECT_NEAR(max_head, 24.057, 0.05);
}

TEST_F(OptiOdomFigures, AuthorsCalibrationMaxErrors) {
  const data::Calibration calib = data::readCalibration(test::optiodomDir() / "authors-calib.yaml");
  double max_pos = 0, max_head = 0;
  for (int run = 0; run < 4; ++run) {
    const auto r = deadReckoning(run, {data::Alignment::kNone, 0.02, 1.0}, &calib);
    max_pos = std::max(max_pos, r.ate_m.max);
    max_head = std::max(max_head, r.heading_deg.max);
  }
  EXPECT_NEAR(max_pos, 0.052558, 0.0005);
  EXPECT_NEAR(max_head, 8.353, 0.05);
}

TEST_F(OptiOdomFigures, TumBenchmarkTable) {
  struct Row { double ate_rmse, ate_max, rpe_t, rpe_r; };
  const Row published[4] = {{0.055479, 0.109398, 0.008810, 1.309238},
                            {0.061060, 0.128868, 0.008716, 1.273063},
                            {0.056309, 0.143851, 0.006744, 1.459770},
                            {0.040790, 0.099747, 0.006434, 1.417204}};
  for (int run = 0; run < 4; ++run) {
    SCOPED_TRACE("run " + std::to_string(run + 1));
    const auto r = deadReckoning(run, {data::Alignment::kSE2, 0.02, 1.0});
    EXPECT_NEAR(r.ate_m.rmse, published[run].ate_rmse, 1e-4);
    EXPECT_NEAR(r.ate_m.max, published[run].ate_max, 1e-4);
    EXPECT_NEAR(r.rpe_translation_m.rmse, published[run].rpe_t, 1e-4);
    EXPECT_NEAR(r.rpe_rotation_deg.rmse, published[run].rpe_r, 0.01);
  }
}

// The same figure through the command line: import, replay, evaluate --json.
TEST_F(OptiOdomFigures, CommandLineEndToEnd) {
  const std::string bin = OMNILOC_BINARY;
  const auto out = dir_->path() / "cli";
  const std::string run3 = (test::optiodomDir() / "080920201205_run-03.csv").string();
  const std::string meta = (test::optiodomDir() / "080920201205_metadata.csv").string();
  ASSERT_EQ(std::system((bin + " import optiodom " + run3 + " --metadata " + meta + " --out " + out.string() + " > /dev/null").c_str()), 0);
  ASSERT_EQ(std::system((bin + " replay " + (out / "run-01").string() + " --out " + (out / "replay").string() + " > /dev/null 2>&1").c_str()), 0);
  ASSERT_EQ(std::system((bin + " evaluate " + (out / "run-01/groundtruth.tum").string() + " " +
                         (out / "replay/odometry.tum").string() + " --align none --json " + (out / "m.json").string() + " > /dev/null").c_str()), 0);
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(out / "m.json"));
  EXPECT_NEAR(j["max_position_error_m"].get<double>(), 0.238466, 0.0005);
  // A bad flag value gives a non-zero exit.
  EXPECT_NE(std::system((bin + " replay " + (out / "run-01").string() + " --out " + (out / "x").string() + " --initial-pose 1,2 2> /dev/null").c_str()), 0);
}

}  // namespace
}  // namespace omniloc
