// Robust odometry on the real OptiOdom square runs (data/examples/optiodom-omni4-square):
// slip intervals found, and the max position error with slipping wheels excluded never worse
// than plain least squares (nominal parameters, anchored at the first ground-truth pose).

#include <omniloc/data/dataset.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <fmt/format.h>

#include <gtest/gtest.h>

#include "support/optiodom_runs.h"

namespace omniloc::odometry {
namespace {

class RobustReal : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    folders_ = test::importOptiOdomRuns(dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }
  static double maxError(const data::Dataset& d, const data::Trajectory& odo) {
    return test::scoreDeadReckoning(d, odo).ate_m.max;
  }
  static test::TempDir* dir_;
  static std::vector<std::filesystem::path> folders_;
};
test::TempDir* RobustReal::dir_ = nullptr;
std::vector<std::filesystem::path> RobustReal::folders_;

TEST_F(RobustReal, SlipExclusionNeverWorseThanPlainLeastSquares) {
  double worst_ls = 0, worst_robust = 0;
  size_t slips = 0;
  for (int run = 0; run < 4; ++run) {
    SCOPED_TRACE("run " + std::to_string(run + 1));
    const data::Dataset d = data::loadDataset(folders_[static_cast<size_t>(run)]);
    const OdometryResult r = robustOdometry(d.platform, d.encoders);
    const double e_ls = maxError(d, deadReckon(d.platform, d.encoders));
    const double e_robust = maxError(d, r.trajectory);
    std::printf("run %d: %zu glitches, %zu slip intervals; max position error LS %.6f m, robust %.6f m\n", run + 1,
                r.decoded.glitches.size(), r.slips.size(), e_ls, e_robust);
    EXPECT_LE(e_robust, e_ls);
    EXPECT_GT(r.slips.size(), 0u);  // the real robot's residual does leave the quantisation model
    for (const SlipInterval& s : r.slips) {
      EXPECT_LT(s.t_start_s, s.t_end_s);
      EXPECT_GT(s.peak_rad, 0.0);
    }
    worst_ls = std::max(worst_ls, e_ls);
    worst_robust = std::max(worst_robust, e_robust);
    slips += r.slips.size();
  }
  std::printf("runs 1-4: %zu slip intervals; max position error LS %.6f m, slipping wheels excluded %.6f m\n", slips,
              worst_ls, worst_robust);
  EXPECT_NEAR(worst_ls, 0.238466, 0.0005);
  // README: 48 intervals (13, 11, 11, 13; the automatic noise model learns on every run), 0.233828 m
  // with the slipping wheels excluded at the default gate 0.7 (0.233904 m at 0.75; nominal
  // model: 121 intervals, 0.236624 m).
  EXPECT_EQ(slips, 48u);
  EXPECT_NEAR(worst_robust, 0.233828, 1e-6);
}

// The default end (slip.h: change point in the last flagged window, not before the trimmed end)
// against the single-increment trim alone: the same intervals, the same starts, ends never
// earlier; both never worse than plain least squares. Prints each interval that differs.
TEST_F(RobustReal, ChangePointEndOnlyMovesEndsLater) {
  OdometryOptions trim;
  trim.slip.change_point_end = false;
  for (int run = 0; run < 4; ++run) {
    SCOPED_TRACE("run " + std::to_string(run + 1));
    const data::Dataset d = data::loadDataset(folders_[static_cast<size_t>(run)]);
    const OdometryResult r = robustOdometry(d.platform, d.encoders), t = robustOdometry(d.platform, d.encoders, trim);
    const double e_ls = maxError(d, deadReckon(d.platform, d.encoders));
    std::printf("run %d: max position error LS %.6f m, trim only %.6f m, default %.6f m\n", run + 1, e_ls,
                maxError(d, t.trajectory), maxError(d, r.trajectory));
    EXPECT_LE(maxError(d, t.trajectory), e_ls);
    ASSERT_EQ(r.slips.size(), t.slips.size());
    size_t later = 0;
    for (size_t i = 0; i < r.slips.size(); ++i) {
      EXPECT_EQ(r.slips[i].first, t.slips[i].first);
      EXPECT_GE(r.slips[i].last, t.slips[i].last);
      if (r.slips[i].last == t.slips[i].last) continue;
      ++later;
      std::printf("  %.2f-%.2f s wheel %d (%.3f) -> end %.2f s wheel %d (%.3f)\n", t.slips[i].t_start_s,
                  t.slips[i].t_end_s, t.slips[i].wheel + 1, t.slips[i].confidence, r.slips[i].t_end_s,
                  r.slips[i].wheel + 1, r.slips[i].confidence);
    }
    EXPECT_GT(later, 0u);  // the comparison is not empty
  }
}

// Report-only decoding without slip exclusion is plain least squares: the foundation's
// figures, pose by pose (the carried-heading integrator to rounding).
TEST_F(RobustReal, ReportOnlyEqualsPlainDeadReckoning) {
  for (int run = 0; run < 4; ++run) {
    const data::Dataset d = data::loadDataset(folders_[static_cast<size_t>(run)]);
    OdometryOptions o;
    o.decode.report_only = true;
    o.exclude_slipping_wheel = false;
    const OdometryResult r = robustOdometry(d.platform, d.encoders, o);
    const data::Trajectory ls = deadReckon(d.platform, d.encoders);
    ASSERT_EQ(r.trajectory.size(), ls.size());
    double diff = 0;
    for (size_t k = 0; k < ls.size(); ++k)
      diff = std::max({diff, std::abs(r.trajectory.T_world_body[k].x - ls.T_world_body[k].x),
                       std::abs(r.trajectory.T_world_body[k].y - ls.T_world_body[k].y),
                       std::abs(r.trajectory.T_world_body[k].phi - ls.T_world_body[k].phi)});
    EXPECT_LT(diff, 1e-10);
    EXPECT_FALSE(r.decoded.glitches.empty());  // stuck runs are still reported
  }
}

// omniloc replay writes slip.csv, odometry_cov.csv and glitches.csv beside odometry.tum;
// non-increasing time is an error unless --lenient-time, which reports and drops the row.
TEST_F(RobustReal, ReplayWritesSlipCovarianceAndGlitches) {
  const std::string bin = OMNILOC_BINARY;
  const auto out = dir_->path() / "replay-robust";
  ASSERT_EQ(std::system((bin + " replay " + folders_[0].string() + " --out " + out.string() + " --robust > /dev/null 2>&1").c_str()), 0);
  const data::Dataset d = data::loadDataset(folders_[0]);
  const OdometryResult r = robustOdometry(d.platform, d.encoders);
  auto lines = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::vector<std::string> v;
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  };
  const auto slip = lines(out / "slip.csv");
  ASSERT_EQ(slip.size(), r.slips.size() + 1);
  EXPECT_EQ(slip[0], "t_start,t_end,wheel,peak,confidence");
  EXPECT_EQ(slip[1].substr(0, slip[1].find(',')), fmt::format("{:.6f}", r.slips[0].t_start_s));
  const auto cov = lines(out / "odometry_cov.csv");
  ASSERT_EQ(cov.size(), d.encoders.size() + 1);
  EXPECT_EQ(cov[0], "t,xx,xy,xphi,yy,yphi,phiphi");
  EXPECT_EQ(lines(out / "glitches.csv").size(), r.decoded.glitches.size() + 1);

  // --slip-attribution inertia is SlipOptions::withInertia: the same intervals, its confidences.
  const auto out_i = dir_->path() / "replay-inertia";
  ASSERT_EQ(std::system((bin + " replay " + folders_[0].string() + " --out " + out_i.string() +
                         " --robust --slip-attribution inertia > /dev/null 2>&1").c_str()), 0);
  OdometryOptions inertia;
  inertia.slip = odometry::SlipOptions::withInertia();
  const OdometryResult ri = robustOdometry(d.platform, d.encoders, inertia);
  const auto slip_i = lines(out_i / "slip.csv");
  ASSERT_EQ(slip_i.size(), ri.slips.size() + 1);
  size_t renamed = 0;
  for (size_t k = 0; k < ri.slips.size(); ++k) {
    EXPECT_EQ(slip_i[k + 1].substr(slip_i[k + 1].rfind(',') + 1), fmt::format("{:.4f}", ri.slips[k].confidence));
    renamed += ri.slips[k].wheel != r.slips[k].wheel;
  }
  EXPECT_GT(renamed, 0u);

  // A repeated time stamp.
  const auto bad = dir_->path() / "bad";
  std::filesystem::copy(folders_[0], bad);
  std::vector<std::string> enc = lines(bad / "encoders.csv");
  enc.insert(enc.begin() + 11, enc[10]);
  {
    std::ofstream f(bad / "encoders.csv");
    for (const auto& l : enc) f << l << "\n";
  }
  const std::string err = (dir_->path() / "err.txt").string();
  EXPECT_NE(std::system((bin + " replay " + bad.string() + " --out " + (dir_->path() / "x").string() + " 2> " + err).c_str()), 0);
  const auto msg = lines(err);
  ASSERT_FALSE(msg.empty());
  EXPECT_NE(msg[0].find("encoders.csv:12: t: time does not increase"), std::string::npos) << msg[0];
  ASSERT_EQ(std::system((bin + " replay " + bad.string() + " --out " + (dir_->path() / "y").string() + " --lenient-time > /dev/null 2>&1").c_str()), 0);
  const auto g = lines(dir_->path() / "y" / "glitches.csv");
  EXPECT_NE(std::find_if(g.begin(), g.end(), [](const std::string& l) { return l.rfind("10,10,time_repeat,0,", 0) == 0; }), g.end());
}

}  // namespace
}  // namespace omniloc::odometry
