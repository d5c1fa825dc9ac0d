#include <omniloc/render/camera_render.h>
#include <omniloc/vision/led_pose.h>

#include <ceres/ceres.h>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "support/numeric_jacobian.h"

namespace omniloc::vision {
namespace {

constexpr double kLedHeight = 0.3;

TEST(PlaneCamera, PixelToPlaneInvertsProjection) {
  const data::CameraModel camera = render::defaultCeilingCamera(kLedHeight);
  const PlaneCamera pc(camera, kLedHeight);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.1, 1.1);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector2d q(u(rng), u(rng));
    const Eigen::Vector2d px = render::projectWorldPoint(camera, {q.x(), q.y(), kLedHeight});
    EXPECT_LT((*pc.planeToPixel(q) - px).norm(), 1e-9);
    EXPECT_LT((*pc.pixelToPlane(px) - q).norm(), 1e-10);
  }
  EXPECT_NEAR(pc.metresPerPixel(), 3.0 / 525.0, 1e-12);
}

// Newton undistortion against OpenCV's iterative cv::undistortPoints (run to convergence).
TEST(PlaneCamera, UndistortMatchesOpenCv) {
  const data::CameraModel camera = render::defaultCeilingCamera(kLedHeight);
  const PlaneCamera pc(camera, kLedHeight);
  cv::Mat K, D;
  cv::eigen2cv(camera.camera_matrix, K);
  Eigen::Matrix<double, 1, 5> d = camera.distortion.transpose();
  cv::eigen2cv(d, D);
  std::vector<cv::Point2d> px, out;
  for (double c = 5; c < 640; c += 90)
    for (double r = 5; r < 480; r += 70) px.emplace_back(c, r);
  cv::undistortPoints(px, out, K, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 200, 0));
  for (size_t i = 0; i < px.size(); ++i) {
    const Eigen::Vector2d mine = *pc.undistort({px[i].x, px[i].y});
    EXPECT_NEAR(mine.x(), out[i].x, 1e-7);
    EXPECT_NEAR(mine.y(), out[i].y, 1e-7);
  }
}

// Analytic J_q_px against central differences.
TEST(PlaneCamera, JacobianMatchesCentralDifferences) {
  const data::CameraModel camera = render::defaultCeilingCamera(kLedHeight);
  const PlaneCamera pc(camera, kLedHeight);
  for (const Eigen::Vector2d& px : {Eigen::Vector2d(320, 240), Eigen::Vector2d(20, 15),
                                   Eigen::Vector2d(610, 450), Eigen::Vector2d(100, 400)}) {
    Eigen::Matrix2d J;
    ASSERT_TRUE(pc.pixelToPlane(px, &J));
    const Eigen::MatrixXd Jn = test::numericJacobian([&](const Eigen::Vector2d& p) { return *pc.pixelToPlane(p); }, px, 1e-4);
    EXPECT_LT((J - Jn).norm(), 1e-9 * J.norm() + 1e-12) << J << "\n" << Jn;
  }
}

// The same cost, solved by Ceres with numeric derivatives.
struct PlaneResidual {
  Eigen::Vector2d p_body, q;
  Eigen::Matrix2d sqrt_info;
  bool operator()(const double* x, double* r) const {
    const Eigen::Vector2d pred = Eigen::Vector2d(x[0], x[1]) + Eigen::Rotation2Dd(x[2]) * p_body;
    Eigen::Map<Eigen::Vector2d> res(r);
    res = sqrt_info * (pred - q);
    return true;
  }
};

TEST(FitPose, MatchesNumericLeastSquaresAndItsCovariance) {
  const Eigen::Matrix<double, 3, 2> P = render::defaultLedPositions();
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const mrpt::math::TPose2D truth(u(rng), u(rng), 3 * u(rng));
    std::vector<LedObservation> obs;
    const int count = trial % 4 == 0 ? 2 : 3;  // pairs too
    for (int led = 0; led < count; ++led) {
      Eigen::Matrix2d A;
      A << 1 + 0.5 * u(rng), 0.3 * u(rng), 0.3 * u(rng), 1 + 0.5 * u(rng);
      const Eigen::Matrix2d cov = 1e-8 * A * A.transpose();
      const Eigen::Vector2d q = Eigen::Vector2d(truth.x, truth.y) +
                                Eigen::Rotation2Dd(truth.phi) * P.row(led).transpose() +
                                cov.llt().matrixL() * Eigen::Vector2d(n(rng), n(rng));
      obs.push_back({(led + trial) % 3, q, cov});
    }
    // identities rotated: observation k belongs to LED (k + trial) % 3, re-simulate its point
    for (auto& o : obs)
      o.q_world = Eigen::Vector2d(truth.x, truth.y) + Eigen::Rotation2Dd(truth.phi) * P.row(o.led).transpose() +
                  o.covariance_m2.llt().matrixL() * Eigen::Vector2d(n(rng), n(rng));
    const std::optional<PoseFit> fit = fitPose(P, obs);
    ASSERT_TRUE(fit);
    double x[3] = {truth.x + 0.01, truth.y - 0.01, truth.phi + 0.02};
    ceres::Problem problem;
    for (const auto& o : obs) {
      const Eigen::Matrix2d info = o.covariance_m2.inverse();
      const Eigen::Matrix2d L = info.llt().matrixL().transpose();
      problem.AddResidualBlock(
          new ceres::NumericDiffCostFunction<PlaneResidual, ceres::CENTRAL, 2, 3>(
              new PlaneResidual{P.row(o.led).transpose(), o.q_world, L}),
          nullptr, x);
    }
    ceres::Solver::Options so;
    so.function_tolerance = 1e-16;
    so.parameter_tolerance = 1e-14;
    so.gradient_tolerance = 1e-16;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    EXPECT_NEAR(fit->T_world_body.x, x[0], 1e-9);
    EXPECT_NEAR(fit->T_world_body.y, x[1], 1e-9);
    EXPECT_NEAR(std::remainder(fit->T_world_body.phi - x[2], 2 * M_PI), 0, 1e-9);
    EXPECT_NEAR(fit->chi2, 2 * summary.final_cost, 1e-6 * std::max(1.0, fit->chi2));
    ceres::Covariance::Options co;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> blocks{{x, x}};
    ASSERT_TRUE(covariance.Compute(blocks, &problem));
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> C;
    covariance.GetCovarianceBlock(x, x, C.data());
    EXPECT_LT((fit->covariance - C).norm(), 1e-4 * C.norm()) << fit->covariance << "\n" << C;
  }
}

TEST(FitPose, NoiselessIsExactAndNeedsTwoDistinctLeds) {
  const Eigen::Matrix<double, 3, 2> P = render::defaultLedPositions();
  const mrpt::math::TPose2D truth(0.3, -0.2, 2.9);
  std::vector<LedObservation> obs;
  for (int led = 0; led < 3; ++led)
    obs.push_back({led, Eigen::Vector2d(truth.x, truth.y) + Eigen::Rotation2Dd(truth.phi) * P.row(led).transpose(),
                   1e-8 * Eigen::Matrix2d::Identity()});
  const auto fit = fitPose(P, obs);
  ASSERT_TRUE(fit);
  EXPECT_NEAR(fit->T_world_body.x, truth.x, 1e-12);
  EXPECT_NEAR(fit->T_world_body.y, truth.y, 1e-12);
  EXPECT_NEAR(fit->T_world_body.phi, truth.phi, 1e-12);
  EXPECT_LT(fit->chi2, 1e-12);
  EXPECT_FALSE(fitPose(P, {obs[0]}));
  EXPECT_FALSE(fitPose(P, {obs[0], obs[0]}));
  // The mirrored triangle does not fit any SE(2) pose.
  std::vector<LedObservation> mirrored = obs;
  for (auto& o : mirrored) o.q_world.y() = -o.q_world.y();
  EXPECT_GT(fitPose(P, mirrored)->chi2, 1e4);
}

}  // namespace
}  // namespace omniloc::vision
