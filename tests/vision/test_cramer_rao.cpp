// Cramér-Rao bounds of the LED tracker (vision/cramer_rao.h): the detector's Gaussian fit
// against the centre bound on simulated spots (Monte Carlo), unclipped and clipped; the pose
// bound against fitPose's covariance for the same pixel covariances.
#include <omniloc/render/camera_render.h>
#include <omniloc/vision/cramer_rao.h>
#include <omniloc/vision/detector.h>
#include <omniloc/vision/led_pose.h>

#include <cmath>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

namespace omniloc::vision {
namespace {

struct MonteCarlo {
  double spread_px = 0;  // rms per axis of (error - bias)
  double bias_px = 0;    // |mean error|
  double bound_px = 0;   // sqrt of the mean per-axis centre bound
  int found = 0, trials = 0;
};

// Spots (render::addSpot, the simulator's model) at random sub-pixel centres on a 64 x 64
// background with Gaussian noise, rounded to 8 bits (clipped at 255), found by detectSpots.
MonteCarlo measure(double peak, double sigma_px, double noise, int trials, uint32_t seed, bool censor = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(28, 36);
  cv::RNG cv_rng(seed);
  DetectorOptions o;
  o.fit_half = std::max(3, static_cast<int>(std::ceil(2.5 * sigma_px)));
  o.censor_clipped = censor;
  const double background = 15;
  // 8-bit rounding adds 1/12 DN^2 to the noise.
  SpotImageModel model{peak, sigma_px, background, std::sqrt(noise * noise + 1.0 / 12), 255.0};
  MonteCarlo mc;
  std::vector<Eigen::Vector2d> err;
  double bound2 = 0;
  for (int t = 0; t < trials; ++t) {
    cv::Mat img(64, 64, CV_32F, cv::Scalar(background));
    const Eigen::Vector2d c(u(rng), u(rng));
    render::addSpot(img, c, sigma_px, peak);
    cv::Mat n(img.size(), CV_32F);
    cv_rng.fill(n, cv::RNG::NORMAL, 0, noise);
    img += n;
    cv::Mat img8;
    img.convertTo(img8, CV_8U);  // rounds and saturates at 255
    ++mc.trials;
    const std::optional<Eigen::Matrix2d> b = spotCentreBound(model, c);
    EXPECT_TRUE(b);
    if (b) bound2 += b->trace() / 2;
    const std::vector<Spot> spots = detectSpots(img8, o);
    if (spots.size() != 1) continue;
    ++mc.found;
    err.push_back(spots[0].centre_px - c);
  }
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  for (const auto& e : err) bias += e / static_cast<double>(err.size());
  for (const auto& e : err) mc.spread_px += (e - bias).squaredNorm() / 2 / static_cast<double>(err.size());
  mc.spread_px = std::sqrt(mc.spread_px);
  mc.bias_px = bias.norm();
  mc.bound_px = std::sqrt(bound2 / mc.trials);
  return mc;
}

// The detector's Gaussian fit is efficient: its spread is at the centre bound for unclipped
// spots, and with clipped pixels censored (detector.h) also for spots clipped at 1.3 x and at
// 4 x full scale; taken at face value, the clipped plateau of a 4 x spot costs a factor 14.
TEST(CramerRao, DetectorAgainstTheCentreBound) {
  fmt::print("peak  sigma noise | spread    bound     ratio  bias     found\n");
  const MonteCarlo free = measure(150, 1.6, 2.5, 400, 3);
  const MonteCarlo clipped = measure(1.3 * (255 - 15), 1.6, 2.5, 400, 3);
  const MonteCarlo small = measure(150, 1.0, 2.5, 400, 4);
  const MonteCarlo deep = measure(4.0 * (255 - 15), 1.6, 2.5, 400, 5);
  const MonteCarlo face = measure(4.0 * (255 - 15), 1.6, 2.5, 400, 5, false);
  for (const auto& [peak, sigma, mc] : {std::tuple{150.0, 1.6, free}, std::tuple{312.0, 1.6, clipped},
                                        std::tuple{150.0, 1.0, small}, std::tuple{960.0, 1.6, deep},
                                        std::tuple{-960.0, 1.6, face}})
    fmt::print("{:5.0f} {:5.1f} {:5.1f} | {:.5f}  {:.5f}  {:.3f}  {:.5f}  {}/{}\n", peak, sigma, 2.5, mc.spread_px,
               mc.bound_px, mc.spread_px / mc.bound_px, mc.bias_px, mc.found, mc.trials);
  EXPECT_EQ(free.found, free.trials);
  EXPECT_EQ(clipped.found, clipped.trials);
  // Measured 2026-12-22 (400 spots each; the ratio's own Monte Carlo sd is ~4 %): 0.973, 1.003
  // (1.028 at face value), 0.968, 1.016 at 4 x full scale; the face-value fit (peak printed
  // negative) 13.9 with a 0.14 px bias.
  EXPECT_NEAR(free.spread_px / free.bound_px, 1.0, 0.12);
  EXPECT_NEAR(small.spread_px / small.bound_px, 1.0, 0.12);
  EXPECT_NEAR(clipped.spread_px / clipped.bound_px, 1.0, 0.12);
  EXPECT_EQ(deep.found, deep.trials);
  EXPECT_NEAR(deep.spread_px / deep.bound_px, 1.0, 0.12);
  EXPECT_LT(deep.bias_px, 0.003);
  EXPECT_GT(face.spread_px / face.bound_px, 10.0);
}

// The censored information: at a peak 1.3 x full scale the centre bound is larger than that
// of the same spot without clipping, and an all-clipped pixel block carries (almost) nothing.
TEST(CramerRao, ClippingRaisesTheCentreBound) {
  SpotImageModel m{1.3 * 240, 1.6, 15, 2.5, 255};
  SpotImageModel unclipped = m;
  unclipped.full_scale_dn = std::numeric_limits<double>::infinity();
  const Eigen::Vector2d c(32.3, 31.8);
  const double clipped_px = std::sqrt(spotCentreBound(m, c)->trace() / 2),
               free_px = std::sqrt(spotCentreBound(unclipped, c)->trace() / 2);
  fmt::print("centre bound: clipped {:.5f} px, unclipped {:.5f} px\n", clipped_px, free_px);
  // Measured: 1.047 (the few clipped core pixels carried ~9 % of the information).
  EXPECT_NEAR(clipped_px / free_px, 1.047, 0.01);
  // Noise halves -> bound halves without clipping (information ~ 1 / sigma_n^2).
  SpotImageModel quiet = unclipped;
  quiet.noise_dn = 1.25;
  EXPECT_NEAR(std::sqrt(spotCentreBound(quiet, c)->trace() / 2) / free_px, 0.5, 1e-6);
  SpotImageModel bad = m;
  bad.noise_dn = 0;
  EXPECT_FALSE(spotCentreBound(bad, c));
}

// poseBound is fitPose's covariance for the same pixel covariances (independent code paths:
// one propagates the bound, the other is the Gauss-Newton H^-1 of the pose fit).
TEST(CramerRao, PoseBoundIsTheFitCovarianceOfTheSamePixelCovariances) {
  const data::CameraModel camera_model = render::defaultCeilingCamera(0.3);
  const PlaneCamera camera(camera_model, 0.3);
  const Eigen::Matrix<double, 3, 2> leds = render::defaultLedPositions();
  const mrpt::math::TPose2D T(0.21, -0.13, 0.7);
  std::array<Eigen::Matrix2d, 3> C;
  C[0] << 4e-4, 1e-5, 1e-5, 3e-4;
  C[1] << 2e-4, 0, 0, 2e-4;
  C[2] << 9e-4, -2e-4, -2e-4, 5e-4;
  const std::optional<Eigen::Matrix3d> bound = poseBound(camera, leds, T, C, {true, true, true});
  ASSERT_TRUE(bound);
  std::vector<LedObservation> obs;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Vector2d p = leds.row(i).transpose();
    const Eigen::Vector2d q(T.x + std::cos(T.phi) * p.x() - std::sin(T.phi) * p.y(),
                            T.y + std::sin(T.phi) * p.x() + std::cos(T.phi) * p.y());
    Eigen::Matrix2d J;
    ASSERT_TRUE(camera.pixelToPlane(*camera.planeToPixel(q), &J));
    obs.push_back({i, q, J * C[static_cast<size_t>(i)] * J.transpose()});
  }
  const std::optional<PoseFit> fit = fitPose(leds, obs);
  ASSERT_TRUE(fit);
  EXPECT_LT((*bound - fit->covariance).norm() / fit->covariance.norm(), 1e-6);
  EXPECT_FALSE(poseBound(camera, leds, T, C, {true, false, false}));
}

}  // namespace
}  // namespace omniloc::vision
