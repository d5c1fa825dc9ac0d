// odometry/twist_solver.h against the copies it replaced (support/legacy_odometry.h): the one
// increment covariance equals fusion's and live's formulas to rounding and the closed loop's bit
// for bit (a closed loop amplifies rounding: omniloc control's output must not move) on the
// wheel increments of the bundled real runs and of a simulated log with slip; the one masked
// solver is odometry's fit bit for bit, decides rank as fusion's FullPivLU did on every mask of
// the project's platforms, and agrees with fusion's LU inverse to rounding.

#include <omniloc/data/dataset.h>
#include <omniloc/data/platform.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/twist_solver.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "support/legacy_odometry.h"
#include "support/optiodom_runs.h"
#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

struct Recording {
  std::string name;
  data::Platform platform;
  DecodedEncoders decoded;
};

std::vector<Recording> recordings() {
  std::vector<Recording> out;
  test::TempDir dir;
  for (const auto& folder : test::importOptiOdomRuns(dir.path())) {
    const data::Dataset d = data::loadDataset(folder);
    out.push_back({folder.filename().string(), d.platform, robustOdometry(d.platform, d.encoders).decoded});
  }
  test::SimOptions o;
  o.seed = 5;
  o.slips = {{8.0, 9.5, 0, 1.0, 4.0}, {20.0, 21.0, 1, 0.4, 0.0}};
  const test::SimLog sim = test::simulate(test::simPlatform(), o);
  out.push_back({"simulated", test::simPlatform(), robustOdometry(test::simPlatform(), sim.log).decoded});
  return out;
}

// max |a - b| / max |b| (b != 0).
double relative(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-300, b.cwiseAbs().maxCoeff());
}

TEST(IncrementCovariance, EqualsTheReplacedFormulas) {
  double worst_fusion = 0, worst_live = 0, worst_closed = 0;
  size_t samples = 0;
  for (const Recording& r : recordings()) {
    SCOPED_TRACE(r.name);
    const Eigen::MatrixX3d J = data::wheelJacobian(r.platform.layout());
    ASSERT_EQ(J.rows(), 4);
    const LeastSquaresKinematics kin(r.platform.layout());
    const Eigen::Matrix<double, 4, 3> J4 = J;
    const Eigen::Matrix<double, 3, 4> J_pinv = (J4.transpose() * J4).inverse() * J4.transpose();
    const double q = r.platform.radPerCount();
    for (size_t k = 1; k < r.decoded.size(); ++k) {
      const Eigen::VectorXd dtheta = r.decoded.dtheta.col(static_cast<Eigen::Index>(k));
      const uint32_t mask = r.decoded.excluded[k] | (1u << (k % 4));  // fusion: glitches and a slip wheel
      const Eigen::Matrix3Xd Jm = test::legacy::maskedPinvLu(J, mask);
      for (double sigma : {5e-4, 0.03}) {
        const Eigen::Matrix3d fused = test::legacy::incrementCovarianceFusion(Jm, dtheta, q, sigma);
        if (fused.cwiseAbs().maxCoeff() > 0)
          worst_fusion = std::max(worst_fusion, relative(incrementCovariance(Jm, dtheta, q, sigma), fused));
        const Eigen::Matrix3d live = test::legacy::incrementCovarianceLive(kin.J_twist_wheels(), dtheta, q, sigma);
        worst_live = std::max(worst_live, relative(incrementCovariance(kin.J_twist_wheels(), dtheta, q, sigma), live));
      }
      const double k_since_fix = static_cast<double>(k % 40);  // 40 steps between camera fixes
      const Eigen::Vector4d d4 = dtheta;
      const Eigen::Matrix3d closed = test::legacy::incrementCovarianceClosedLoop(J_pinv, d4, q, 0.01, k_since_fix);
      worst_closed =
          std::max(worst_closed, relative(incrementCovariance(J_pinv, d4, q, 0.01, 2.0 * k_since_fix + 1.0), closed));
      ++samples;
    }
  }
  std::printf("%zu samples: max relative difference fusion %.3g, live %.3g, closed loop %.3g\n", samples,
              worst_fusion, worst_live, worst_closed);
  EXPECT_GT(samples, 10000u);
  EXPECT_LE(worst_fusion, 1e-12);
  EXPECT_LE(worst_live, 1e-12);
  EXPECT_EQ(worst_closed, 0.0);  // the closed loop's own arithmetic: its runs stay bit for bit
}

// Q = (q^2/6) J^+ J^+T at rest; the radius term scales with s and dtheta^2.
TEST(IncrementCovariance, QuantisationAtRestRadiusTermScales) {
  const data::Platform p = test::simPlatform();
  const LeastSquaresKinematics kin(p.layout());
  const Eigen::Matrix3Xd& Jp = kin.J_twist_wheels();
  const double q = p.radPerCount();
  const Eigen::Matrix3d Qw = q * q / 6.0 * Jp * Jp.transpose();
  EXPECT_LE(relative(incrementCovariance(Jp, Eigen::Vector4d::Zero(), q, 0.01), Qw), 1e-15);
  const Eigen::Vector4d dtheta(0.01, -0.02, 0.03, 0.005);
  const Eigen::Matrix3d r1 = incrementCovariance(Jp, dtheta, q, 0.01) - Qw;
  const Eigen::Matrix3d r5 = incrementCovariance(Jp, dtheta, q, 0.01, 5.0) - Qw;
  EXPECT_LE(relative(r5, 5.0 * r1), 1e-12);
  EXPECT_LE(relative(incrementCovariance(Jp, 2.0 * dtheta, q, 0.01) - Qw, 4.0 * r1), 1e-12);
}

// The 4-wheel platforms of the project: tests' simulated one, the bundled real OptiOdom one,
// live's, and the simulator's default.
std::vector<data::Platform> platforms() {
  std::vector<data::Platform> out{test::simPlatform(),
                                  data::readPlatform(test::sourceDir() / "tests/live/platform.yaml")};
  test::TempDir dir;
  const auto folders = test::importOptiOdomRuns(dir.path());
  out.push_back(data::loadDataset(folders.front()).platform);
  return out;
}

TEST(MaskedTwistSolver, OdometrysFitBitForBitAndFusionsRankDecision) {
  double worst_lu = 0;
  int determined = 0, undetermined = 0;
  for (const data::Platform& p : platforms()) {
    const Eigen::MatrixX3d J = data::wheelJacobian(p.layout());
    MaskedTwistSolver solver(J);
    for (uint32_t mask = 0; mask < (1u << J.rows()); ++mask) {
      SCOPED_TRACE("mask " + std::to_string(mask));
      bool ok = false;
      const Eigen::Matrix3Xd ldlt = test::legacy::maskedPinvLdlt(J, mask, ok);
      const Eigen::Matrix3Xd* P = solver.pinv(mask);
      EXPECT_EQ(P != nullptr, ok);
      EXPECT_EQ(P != nullptr, test::legacy::maskedInvertibleLu(J, mask));
      EXPECT_EQ(solver.pinv(mask), P);  // cached
      if (!P) {
        ++undetermined;
        continue;
      }
      ++determined;
      EXPECT_EQ(*P, ldlt);  // odometry's fit, the same bits
      const Eigen::Matrix3Xd lu = test::legacy::maskedPinvLu(J, mask);
      worst_lu = std::max(worst_lu, (*P - lu).cwiseAbs().maxCoeff() / lu.cwiseAbs().maxCoeff());
      for (int i = 0; i < J.rows(); ++i) {
        if (mask & (1u << i)) {
          EXPECT_EQ(P->col(i).norm(), 0.0);
        }
      }
      // J_m^+ J_m = I: an exact fit of any rigid motion from the wheels left.
      Eigen::MatrixX3d Jm = J;
      for (int i = 0; i < J.rows(); ++i)
        if (mask & (1u << i)) Jm.row(i).setZero();
      EXPECT_LE((*P * Jm - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
  std::printf("%d masks determined, %d not: max relative |J_m^+ - fusion's LU J_m^+| %.3g\n", determined,
              undetermined, worst_lu);
  EXPECT_EQ(determined, 3 * 5);  // per platform: all four wheels, or any three
  EXPECT_LE(worst_lu, 1e-12);
}

}  // namespace
}  // namespace omniloc::odometry
