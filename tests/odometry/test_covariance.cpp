// Composition Jacobians against central differences, the fast arc integrator against
// composeArc, and the propagated pose covariance against Monte Carlo and against chained
// mrpt::poses::CPosePDFGaussian compositions.

#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/odometry/twist_solver.h>
#include <omniloc/data/platform.h>

#include <cstdio>
#include <random>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <mrpt/poses/CPosePDFGaussian.h>

#include "support/numeric_jacobian.h"
#include "support/slip_sim.h"

namespace omniloc::odometry {
namespace {

using mrpt::math::TPose2D;

Eigen::Vector3d vec(const TPose2D& p) { return {p.x, p.y, p.phi}; }

TEST(Covariance, ComposeArcJacobiansMatchCentralDifferences) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 40; ++trial) {
    const TPose2D pose(u(rng), u(rng), 3 * u(rng));
    const double a = trial < 4 ? std::pow(10.0, -2 - trial) * u(rng) : (trial < 8 ? 0.005 * (trial - 4) : 2 * u(rng));
    const Eigen::Vector3d xi(u(rng), u(rng), a);
    Eigen::Matrix3d A, B;
    composeArcJacobians(pose, xi, A, B);
    const double h = 1e-5;
    const Eigen::MatrixXd An = test::numericJacobian(
        [&](const Eigen::Vector3d& p) { return vec(composeArc({p(0), p(1), p(2)}, xi)); }, vec(pose), h);
    const Eigen::MatrixXd Bn = test::numericJacobian([&](const Eigen::Vector3d& x) { return vec(composeArc(pose, x)); }, xi, h);
    EXPECT_LT((A - An).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
    EXPECT_LT((B - Bn).cwiseAbs().maxCoeff(), 1e-7) << "trial " << trial;
  }
}

TEST(Covariance, ArcIntegratorMatchesComposeArc) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  TPose2D ref(0.3, -0.2, 1.0);
  ArcIntegrator fast(ref);
  for (int k = 0; k < 100000; ++k) {
    const double big = k % 97 == 0 ? 1.5 : 0.05;  // mostly series branch, some sin/cos
    const Eigen::Vector3d xi(0.01 * u(rng), 0.01 * u(rng), big * u(rng));
    ref = composeArc(ref, xi);
    fast.step(xi.x(), xi.y(), xi.z());
  }
  EXPECT_NEAR(fast.pose().x, ref.x, 1e-9);
  EXPECT_NEAR(fast.pose().y, ref.y, 1e-9);
  EXPECT_NEAR(fast.pose().phi, ref.phi, 1e-9);
}

// Monte Carlo of the model the covariance propagates: radius errors eps ~ N(0, sigma_r^2)
// drawn once per run, white wheel noise N(0, q^2/6) per increment. Whitened by the
// propagated covariance, the sample covariance must have all eigenvalues within 10 % of 1.
TEST(Covariance, MatchesMonteCarloWithin10Percent) {
  data::Platform p = test::simPlatform();
  p.encoder_counts_per_rev = 64;  // coarse counts (q = 9.8 mrad) so both noise terms matter
  test::SimOptions o;
  o.duration_s = 15;
  o.seed = 31;
  const test::SimLog sim = test::simulate(p, o);
  OdometryOptions opt;
  opt.slip.enabled = false;
  opt.slip.radius_tolerance = 0.01;
  const OdometryResult r = robustOdometry(p, sim.log, opt);
  const Eigen::Matrix3d P = r.covariance.back();
  const LeastSquaresKinematics kin(p.layout());
  const Eigen::MatrixXd& d = r.decoded.dtheta;
  const double sw = p.radPerCount() / std::sqrt(6.0);
  std::mt19937 rng(37);
  std::normal_distribution<double> N(0.0, 1.0);
  const int runs = 4000;
  std::vector<Eigen::Vector3d> ends(runs);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int m = 0; m < runs; ++m) {
    Eigen::Vector4d scale;
    for (int i = 0; i < 4; ++i) scale(i) = 1.0 + opt.slip.radius_tolerance * N(rng);
    ArcIntegrator arc({0, 0, 0});
    for (Eigen::Index k = 1; k < d.cols(); ++k) {
      Eigen::Vector4d dk = d.col(k);
      for (int i = 0; i < 4; ++i) dk(i) = scale(i) * (dk(i) + sw * N(rng));
      const Eigen::Vector3d xi = kin.bodyIncrement(dk);
      arc.step(xi.x(), xi.y(), xi.z());
    }
    ends[static_cast<size_t>(m)] = vec(arc.pose());
    mean += ends[static_cast<size_t>(m)] / runs;
  }
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
  for (const auto& e : ends) S += (e - mean) * (e - mean).transpose() / (runs - 1);
  const Eigen::Matrix3d L = P.llt().matrixL();
  const Eigen::Matrix3d W = L.triangularView<Eigen::Lower>().solve(
      L.triangularView<Eigen::Lower>().solve(S).transpose());
  const Eigen::Vector3d ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(W).eigenvalues();
  std::printf("MC / propagated covariance, whitened eigenvalues: %.4f %.4f %.4f\n", ev(0), ev(1), ev(2));
  EXPECT_GT(ev.minCoeff(), 0.9) << "P\n" << P << "\nMC\n" << S;
  EXPECT_LT(ev.maxCoeff(), 1.1) << "P\n" << P << "\nMC\n" << S;
  EXPECT_GT(std::sqrt(P(0, 0)), 0.01);  // a covariance that matters (cm level)
}

// Without radius uncertainty the propagation is the chained composition of independent
// increments, which CPosePDFGaussian implements: same covariance to rounding.
TEST(Covariance, EqualsChainedCPosePDFGaussian) {
  const data::Platform p = test::simPlatform();
  test::SimOptions o;
  o.duration_s = 5;
  const test::SimLog sim = test::simulate(p, o);
  OdometryOptions opt;
  opt.slip.enabled = false;
  opt.slip.radius_tolerance = 0.0;
  const OdometryResult r = robustOdometry(p, sim.log, opt);
  const LeastSquaresKinematics kin(p.layout());
  const double var_w = p.radPerCount() * p.radPerCount() / 6.0;
  const Eigen::Matrix3d Qxi = var_w * kin.J_twist_wheels() * kin.J_twist_wheels().transpose();
  mrpt::poses::CPosePDFGaussian pdf(mrpt::poses::CPose2D(0, 0, 0), mrpt::math::CMatrixDouble33());
  for (Eigen::Index k = 1; k < r.decoded.dtheta.cols(); ++k) {
    const Eigen::Vector3d xi = kin.bodyIncrement(r.decoded.dtheta.col(k));
    Eigen::Matrix3d A0, B0;
    composeArcJacobians({0, 0, 0}, xi, A0, B0);
    const Eigen::Matrix3d cov_inc = B0 * Qxi * B0.transpose();
    mrpt::math::CMatrixDouble33 c;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) c(i, j) = cov_inc(i, j);
    pdf += mrpt::poses::CPosePDFGaussian(mrpt::poses::CPose2D(composeArc({0, 0, 0}, xi)), c);
  }
  const Eigen::Matrix3d& P = r.covariance.back();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(P(i, j), pdf.cov(i, j), 1e-9 * P.trace()) << i << "," << j;
  EXPECT_NEAR(pdf.mean.x(), r.trajectory.T_world_body.back().x, 1e-9);
}

// A slip interval's covariance is one hypothesis for the whole interval (odometry.h, Q_s): at
// its end the covariance is the slip-free one plus sum_h p_h e_h e_h^T, e_h the pose that the
// leave-one-out fit without wheel h integrates to over the interval minus the estimate's
// (here plain least squares: the interval is below the exclusion gate). Computed apart with
// composeArc; agreement to first order. Per-sample independent spreads would understate it by
// about the interval's sample count.
TEST(Covariance, SlipSpreadIsOneHypothesisPerInterval) {
  const data::Platform p = test::simPlatform();
  test::SimOptions o;
  o.duration_s = 20;
  o.seed = 41;
  o.radius_sigma = 0;
  o.slips = {{8.0, 9.5, 1, 0.7, 0.0}};  // a skid on wheel 2 (0-based 1)
  const test::SimLog sim = test::simulate(p, o);
  const std::vector<double> prob = {0.1, 0.5, 0.3, 0.1};
  OdometryOptions opt, no_slip;
  opt.exclude_min_confidence = 1.5;  // plain least squares inside, spread about it
  opt.identify_slip_wheels = [&prob](const DecodedEncoders&, std::vector<SlipInterval>& slips) {
    for (SlipInterval& iv : slips) iv.wheel_probability = prob;
  };
  no_slip.slip.enabled = false;
  const OdometryResult r = robustOdometry(p, sim.log, opt), r0 = robustOdometry(p, sim.log, no_slip);
  ASSERT_EQ(r.slips.size(), 1u);
  const SlipInterval& iv = r.slips.front();
  MaskedTwistSolver fits(data::wheelJacobian(p.layout()));
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  for (int h = 0; h < 4; ++h) {
    TPose2D pose = r.trajectory.T_world_body[iv.first - 1];
    for (size_t k = iv.first; k <= iv.last; ++k) {
      const Eigen::Matrix3Xd* F = fits.pinv(r.decoded.excluded[k] | (1u << h));
      const auto& T = r.trajectory.T_world_body;  // no fit without h (a glitch too): the estimate's step
      pose = composeArc(pose, F ? Eigen::Vector3d(*F * r.decoded.dtheta.col(static_cast<Eigen::Index>(k)))
                                : logRelative(T[k - 1], T[k]));
    }
    Eigen::Vector3d e = vec(pose) - vec(r.trajectory.T_world_body[iv.last]);
    e(2) = std::remainder(e(2), 2 * M_PI);
    Q += prob[static_cast<size_t>(h)] * e * e.transpose();
  }
  const Eigen::Matrix3d expected = r0.covariance[iv.last] + Q, got = r.covariance[iv.last];
  const double rel = (got - expected).norm() / expected.norm();
  const double ratio = Q.trace() / r0.covariance[iv.last].trace();
  std::printf("interval %.2f-%.2f s (%zu samples): |P - (P0 + Q)| / |P0 + Q| = %.2e; sd x %.4f m (slip-free %.5f m); "
              "tr Q / tr P0 %.2f\n",
              iv.t_start_s, iv.t_end_s, iv.last - iv.first + 1, rel, std::sqrt(got(0, 0)),
              std::sqrt(r0.covariance[iv.last](0, 0)), ratio);
  // Measured 2026-12-22: 1.03e-02 (the rest is the arcs' nonlinearity: 2.6e-02 for a skid of
  // 0.3 instead of 0.7), tr Q / tr P0 = 4.91.
  EXPECT_LT(rel, 0.015);
  EXPECT_GT(ratio, 0.75 * 4.91);  // the slip's ambiguity is what the covariance adds
  // Folded at the end: the spread stays with the pose afterwards.
  EXPECT_GT(r.covariance.back().trace(), r0.covariance.back().trace() + 0.5 * Q.trace());
}

}  // namespace
}  // namespace omniloc::odometry
