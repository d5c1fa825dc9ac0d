#include <omniloc/render/camera_render.h>
#include <omniloc/vision/detector.h>

#include <cmath>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace omniloc::vision {
namespace {

struct Stats {
  Eigen::Vector2d bias = Eigen::Vector2d::Zero();
  double spread = 0;          // RMS of (error - bias) per axis [px]
  double predicted = 0;       // RMS of the reported per-axis sigma [px]
  int found = 0, trials = 0;
};

// Spots at random sub-pixel positions on a noisy 64x64 background, one at a time.
Stats measure(CentreMethod method, double sigma_px, double noise, int trials, uint32_t seed,
              double peak = 180) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(28, 36);
  cv::RNG cv_rng(seed);
  DetectorOptions o;
  o.method = method;
  o.fit_half = std::max(3, static_cast<int>(std::ceil(2.5 * sigma_px)));
  Stats s;
  std::vector<Eigen::Vector2d> err;
  double pred2 = 0;
  for (int t = 0; t < trials; ++t) {
    cv::Mat img(64, 64, CV_32F, cv::Scalar(15));
    const Eigen::Vector2d c(u(rng), u(rng));
    render::addSpot(img, c, sigma_px, peak);
    if (noise > 0) {
      cv::Mat n(img.size(), CV_32F);
      cv_rng.fill(n, cv::RNG::NORMAL, 0, noise);
      img += n;
    }
    cv::Mat img8;
    img.convertTo(img8, CV_8U);
    const std::vector<Spot> spots = detectSpots(img8, o);
    ++s.trials;
    if (spots.size() != 1) continue;
    ++s.found;
    err.push_back(spots[0].centre_px - c);
    pred2 += spots[0].covariance_px2.trace() / 2;
  }
  for (const auto& e : err) s.bias += e / static_cast<double>(err.size());
  for (const auto& e : err) s.spread += (e - s.bias).squaredNorm() / 2 / static_cast<double>(err.size());
  s.spread = std::sqrt(s.spread);
  s.predicted = std::sqrt(pred2 / std::max(1, s.found));
  return s;
}

// Bias and spread of the centre against spot size and noise, both methods (the measured basis
// for the default, kGaussianFit). Printed as a table; asserted where the choice matters.
TEST(Detector, SubPixelBiasAndSpreadAgainstSpotSizeAndNoise) {
  fmt::print("method    sigma noise | bias_u   bias_v   spread  predicted found\n");
  for (double sigma : {0.8, 1.3, 2.0})
    for (double noise : {0.0, 2.0, 5.0}) {
      const Stats g = measure(CentreMethod::kGaussianFit, sigma, noise, 200, 17);
      const Stats c = measure(CentreMethod::kCentroid, sigma, noise, 200, 17);
      for (const auto& [name, s] : {std::pair{"gauss", g}, std::pair{"centroid", c}})
        fmt::print("{:9} {:5.1f} {:5.1f} | {:+.4f} {:+.4f} {:.4f}  {:.4f}    {}/{}\n", name, sigma,
                   noise, s.bias.x(), s.bias.y(), s.spread, s.predicted, s.found, s.trials);
      EXPECT_EQ(g.found, g.trials);
      EXPECT_LT(g.bias.norm(), 0.01) << sigma << " " << noise;
      if (noise == 0) {
        EXPECT_LT(g.spread, 0.01) << sigma;  // 8-bit quantisation only
      } else {
        // Reported covariance matches the measured spread (within 35 %).
        EXPECT_NEAR(g.predicted / g.spread, 1.0, 0.35) << sigma << " " << noise;
        // Fit beats the centroid on noisy spots.
        EXPECT_LT(g.spread, c.spread) << sigma << " " << noise;
      }
    }
  // The default camera's spots (sigma 1.3, noise 2 DN): at most 0.02 px per axis.
  EXPECT_LT(measure(CentreMethod::kGaussianFit, 1.3, 2.0, 300, 5).spread, 0.02);
}

// 8-bit, 16-bit, gray and BGR frames give the same centres.
TEST(Detector, EightSixteenBitGrayAndColourAgree) {
  const data::CameraModel camera = render::defaultCeilingCamera(0.3);
  data::Platform platform;
  platform.led_positions_body_m = render::defaultLedPositions();
  platform.led_height_m = 0.3;
  render::FrameScene scene;
  scene.T_world_body_exposure = {{0.2, -0.1, 1.0}};
  render::CameraEffects fx;
  fx.noise_sigma = 0;
  std::vector<std::vector<Spot>> results;
  for (int variant = 0; variant < 4; ++variant) {
    fx.sixteen_bit = variant & 1;
    fx.colour = variant & 2;
    std::mt19937 rng(1);
    const cv::Mat frame = render::renderFrame(camera, platform, scene, fx, rng);
    results.push_back(detectSpots(frame));
    ASSERT_EQ(results.back().size(), 3u) << variant;
  }
  for (int led = 0; led < 3; ++led) {
    const Eigen::Vector2d truth =
        render::projectWorldPoint(camera, render::ledWorld(platform, scene.T_world_body_exposure[0], led));
    for (const auto& spots : results) {
      double best = 1e9;
      for (const Spot& s : spots) best = std::min(best, (s.centre_px - truth).norm());
      EXPECT_LT(best, 0.02);
    }
  }
}

TEST(Detector, FullSearchFindsEverySpotAndWindowOnlyItsOwn) {
  cv::Mat img(480, 640, CV_32F, cv::Scalar(15));
  const std::vector<Eigen::Vector2d> truth{{100.3, 50.7}, {400.5, 300.2}, {600.9, 420.4}, {41.0, 460.6}};
  for (const auto& c : truth) render::addSpot(img, c, 1.3, 150);
  cv::Mat n(img.size(), CV_32F);
  cv::RNG(3).fill(n, cv::RNG::NORMAL, 0, 2.0);
  img += n;
  cv::Mat img8;
  img.convertTo(img8, CV_8U);
  DetectorStats stats;
  const std::vector<Spot> spots = detectSpots(img8, {}, &stats);
  EXPECT_NEAR(stats.background, 15, 1.0);
  EXPECT_NEAR(stats.noise, 2.0, 0.3);
  ASSERT_EQ(spots.size(), truth.size());
  for (const auto& c : truth) {
    double best = 1e9;
    for (const Spot& s : spots) best = std::min(best, (s.centre_px - c).norm());
    EXPECT_LT(best, 0.1);
  }
  const std::vector<Spot> near = detectSpotsNear(img8, {398, 302}, 10);
  ASSERT_EQ(near.size(), 1u);
  EXPECT_LT((near[0].centre_px - truth[1]).norm(), 0.1);
  EXPECT_TRUE(detectSpotsNear(img8, {250, 250}, 10).empty());
}

TEST(Detector, RejectsUnsupportedFrames) {
  EXPECT_THROW(detectSpots(cv::Mat()), std::invalid_argument);
  EXPECT_THROW(detectSpots(cv::Mat(10, 10, CV_32F, cv::Scalar(0))), std::invalid_argument);
  EXPECT_THROW(detectSpots(cv::Mat(10, 10, CV_8UC2, cv::Scalar(0))), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::vision
