#include <omniloc/render/camera_render.h>

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

namespace omniloc::render {
namespace {

data::Platform ledPlatform() {
  data::Platform p;
  p.led_positions_body_m = defaultLedPositions();
  p.led_height_m = 0.3;
  return p;
}

// Background-subtracted intensity centroid in a (2 half + 1)^2 window around `guess`.
Eigen::Vector2d centroid(const cv::Mat& image, const Eigen::Vector2d& guess, double background,
                         int half = 8) {
  cv::Mat f;
  image.convertTo(f, CV_64F, image.depth() == CV_16U ? 1.0 / 256 : 1.0);
  const int c0 = static_cast<int>(std::lround(guess.x())), r0 = static_cast<int>(std::lround(guess.y()));
  double s = 0, su = 0, sv = 0;
  for (int r = r0 - half; r <= r0 + half; ++r)
    for (int c = c0 - half; c <= c0 + half; ++c) {
      const double w = f.at<double>(r, c) - background;
      s += w, su += w * c, sv += w * r;
    }
  return {su / s, sv / s};
}

TEST(CameraRender, ProjectionMatchesOpenCvProjectPoints) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  cv::Mat K, D, R, rvec, tvec;
  cv::eigen2cv(camera.camera_matrix, K);
  Eigen::Matrix<double, 1, 5> d = camera.distortion.transpose();
  cv::eigen2cv(d, D);
  Eigen::Matrix3d Rm = camera.T_camera_world.linear();
  Eigen::Vector3d t = camera.T_camera_world.translation();
  cv::eigen2cv(Rm, R);
  cv::eigen2cv(t, tvec);
  cv::Rodrigues(R, rvec);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.4, 1.4);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), 0.3 + 0.1 * u(rng));
    std::vector<cv::Point3d> in{{p.x(), p.y(), p.z()}};
    std::vector<cv::Point2d> out;
    cv::projectPoints(in, rvec, tvec, K, D, out);
    const Eigen::Vector2d mine = projectWorldPoint(camera, p);
    EXPECT_NEAR(mine.x(), out[0].x, 1e-9);
    EXPECT_NEAR(mine.y(), out[0].y, 1e-9);
  }
}

TEST(CameraRender, DefaultCameraLooksDownFromThreeMetres) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const Eigen::Isometry3d T_world_camera = camera.T_camera_world.inverse();
  EXPECT_NEAR(T_world_camera.translation().z() - 0.3, 3.0, 1e-12);
  const Eigen::Vector3d axis_world = T_world_camera.linear().col(2);
  const double tilt_deg = std::acos(-axis_world.z()) * 180 / M_PI;
  EXPECT_GT(tilt_deg, 1.0);
  EXPECT_LT(tilt_deg, 6.0);
  // A platform anywhere in +-0.9 m keeps all LEDs inside the frame with margin.
  const data::Platform platform = ledPlatform();
  for (double x : {-0.9, 0.9})
    for (double y : {-0.9, 0.9})
      for (double phi : {0.0, 2.0, 4.0})
        for (int led = 0; led < 3; ++led) {
          const Eigen::Vector2d px = projectWorldPoint(camera, ledWorld(platform, {x, y, phi}, led));
          EXPECT_GT(px.x(), 10);
          EXPECT_LT(px.x(), 630);
          EXPECT_GT(px.y(), 10);
          EXPECT_LT(px.y(), 470);
        }
}

// Without noise each spot's centroid is its projection (pixel-area integration), 8 and 16 bit,
// for narrow and wide spots.
TEST(CameraRender, NoiselessSpotCentroidIsTheProjection) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.9, 0.9), a(-M_PI, M_PI);
  double worst = 0;
  for (bool sixteen : {false, true})
    for (double sigma : {0.7, 1.3, 2.2})
      for (int trial = 0; trial < 10; ++trial) {
        CameraEffects fx;
        fx.noise_sigma = 0;
        fx.spot_sigma_px = sigma;
        fx.sixteen_bit = sixteen;
        FrameScene scene;
        scene.T_world_body_exposure = {{u(rng), u(rng), a(rng)}};
        const cv::Mat image = renderFrame(camera, platform, scene, fx, rng);
        ASSERT_EQ(image.type(), sixteen ? CV_16UC1 : CV_8UC1);
        for (int led = 0; led < 3; ++led) {
          const Eigen::Vector2d truth =
              projectWorldPoint(camera, ledWorld(platform, scene.T_world_body_exposure[0], led));
          const double e = (centroid(image, truth, fx.background) - truth).norm();
          worst = std::max(worst, e);
          EXPECT_LT(e, 0.05) << "sigma " << sigma << " 16-bit " << sixteen;
        }
      }
  RecordProperty("worst_centroid_error_px", std::to_string(worst));
}

// Motion blur: the centroid of a blurred spot is the mean projection of the sub-poses.
TEST(CameraRender, BlurredSpotCentroidIsMeanOfSubPoseProjections) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  std::mt19937 rng(5);
  CameraEffects fx;
  fx.noise_sigma = 0;
  fx.sixteen_bit = true;
  FrameScene scene;
  scene.T_world_body_exposure = {{0.1, 0.2, 0.3}, {0.115, 0.21, 0.33}};  // ~3 px of motion
  const cv::Mat image = renderFrame(camera, platform, scene, fx, rng);
  const auto sub = exposureSubPoses(scene.T_world_body_exposure, fx.exposure_samples);
  ASSERT_EQ(sub.size(), 8u);
  for (int led = 0; led < 3; ++led) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& T : sub) mean += projectWorldPoint(camera, ledWorld(platform, T, led));
    mean /= static_cast<double>(sub.size());
    EXPECT_LT((centroid(image, mean, fx.background, 10) - mean).norm(), 0.05);
    // and it is really smeared: the start pose projects more than a pixel away
    const Eigen::Vector2d start = projectWorldPoint(camera, ledWorld(platform, scene.T_world_body_exposure[0], led));
    EXPECT_GT((start - mean).norm(), 1.0);
  }
}

// Rolling shutter: a static platform renders as with a global shutter; a moving one shows each
// LED where it was at its own row's time (the fixed point v = proj(T(rowTimeOffset(v))).v).
TEST(CameraRender, RollingShutterDrawsEachLedAtItsRowTime) {
  data::CameraModel global = defaultCeilingCamera(0.3), rolling = global;
  rolling.rolling_shutter_readout_s = 0.02;
  const data::Platform platform = ledPlatform();
  CameraEffects fx;
  fx.noise_sigma = 0;
  fx.sixteen_bit = true;
  const mrpt::math::TPose2D start{0.1, -0.7, 0.4};  // near the image edge: rows far from the middle
  const double vx = 0.6, vy = 1.0, w = 2.0;  // m/s, rad/s (world)
  auto poseAt = [&](double dt) { return mrpt::math::TPose2D(start.x + vx * dt, start.y + vy * dt, start.phi + w * dt); };
  FrameScene still;
  still.T_world_body_exposure = {start};
  still.T_world_body_at = [&](double) { return start; };
  std::mt19937 rng(1);
  const cv::Mat a = renderFrame(global, platform, still, fx, rng), b = renderFrame(rolling, platform, still, fx, rng);
  EXPECT_LE(cv::norm(a, b, cv::NORM_INF), 1.0);  // one count of 65535: summation order only
  FrameScene moving;
  moving.T_world_body_exposure = {start};
  moving.T_world_body_at = poseAt;
  moving.exposure_s = 0.004;
  const cv::Mat image = renderFrame(rolling, platform, moving, fx, rng);
  double shift = 0;
  for (int led = 0; led < 3; ++led) {
    Eigen::Vector2d c = projectWorldPoint(rolling, ledWorld(platform, start, led));
    for (int it = 0; it < 20; ++it) c = projectWorldPoint(rolling, ledWorld(platform, poseAt(rolling.rowTimeOffset(c.y())), led));
    EXPECT_LT((centroid(image, c, fx.background, 12) - c).norm(), 0.03) << "LED " << led;
    shift = std::max(shift, (c - projectWorldPoint(rolling, ledWorld(platform, start, led))).norm());
  }
  EXPECT_GT(shift, 1.0);  // the shutter moved some LED by more than a pixel
  moving.T_world_body_at = nullptr;
  EXPECT_THROW(renderFrame(rolling, platform, moving, fx, rng), std::invalid_argument);
}

TEST(CameraRender, OcclusionNoiseColourAndDeterminism) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  CameraEffects fx;
  FrameScene scene;
  scene.T_world_body_exposure = {{0.0, 0.0, 0.0}};
  scene.led_visible = {true, false, true};
  std::mt19937 rng1(9), rng2(9);
  const cv::Mat a = renderFrame(camera, platform, scene, fx, rng1);
  const cv::Mat b = renderFrame(camera, platform, scene, fx, rng2);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  const Eigen::Vector2d hidden = projectWorldPoint(camera, ledWorld(platform, {0, 0, 0}, 1));
  const Eigen::Vector2d shown = projectWorldPoint(camera, ledWorld(platform, {0, 0, 0}, 0));
  EXPECT_LT(a.at<uint8_t>(static_cast<int>(std::lround(hidden.y())), static_cast<int>(std::lround(hidden.x()))), 30);
  EXPECT_GT(a.at<uint8_t>(static_cast<int>(std::lround(shown.y())), static_cast<int>(std::lround(shown.x()))), 120);
  // Noise: background spread within 5 % of noise_sigma, mean at background.
  cv::Scalar mean, sd;
  cv::meanStdDev(a(cv::Rect(0, 0, 100, 100)), mean, sd);
  EXPECT_NEAR(mean[0], fx.background, 0.1);
  EXPECT_NEAR(sd[0], fx.noise_sigma, 0.05 * fx.noise_sigma);
  fx.colour = true;
  std::mt19937 rng3(9);
  const cv::Mat c = renderFrame(camera, platform, scene, fx, rng3);
  ASSERT_EQ(c.type(), CV_8UC3);
  std::vector<cv::Mat> ch;
  cv::split(c, ch);
  EXPECT_EQ(cv::norm(ch[1], a, cv::NORM_INF), 0.0);
}

// Saturation: a spot of peak 1.3 x full scale (331.5 DN, sigma 1.6 px, issue 16's camera) clips at
// 255 on exactly the pixels whose unclipped value (the pixel-integrated Gaussian, computed here
// from erf) rounds above 255; every other pixel keeps its unclipped value.
TEST(CameraRender, SaturatedSpotClipsAtFullScale) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  std::mt19937 rng(2);
  CameraEffects fx;
  fx.noise_sigma = 0;
  fx.led_peak = 1.3 * 255;
  fx.spot_sigma_px = 1.6;
  FrameScene scene;
  scene.T_world_body_exposure = {{0.13, -0.21, 0.7}};
  const cv::Mat image = renderFrame(camera, platform, scene, fx, rng);
  int clipped_total = 0;
  for (int led = 0; led < 3; ++led) {
    const Eigen::Vector2d centre = projectWorldPoint(camera, ledWorld(platform, scene.T_world_body_exposure[0], led));
    const double k = 1.0 / (std::sqrt(2.0) * fx.spot_sigma_px), flux = fx.led_peak * 2 * M_PI * fx.spot_sigma_px * fx.spot_sigma_px;
    auto mass = [&](int i, double mu) { return 0.5 * (std::erf((i + 0.5 - mu) * k) - std::erf((i - 0.5 - mu) * k)); };
    int clipped = 0, expected_clipped = 0;
    double max_unclipped = 0;
    const int c0 = static_cast<int>(std::lround(centre.x())), r0 = static_cast<int>(std::lround(centre.y()));
    for (int r = r0 - 6; r <= r0 + 6; ++r)
      for (int c = c0 - 6; c <= c0 + 6; ++c) {
        const double v = fx.background + flux * mass(c, centre.x()) * mass(r, centre.y());
        max_unclipped = std::max(max_unclipped, v);
        const int pixel = image.at<uint8_t>(r, c);
        expected_clipped += v >= 254.5;
        clipped += pixel == 255;
        EXPECT_NEAR(pixel, std::min(255.0, v), 0.501) << "LED " << led << " pixel " << c << ", " << r;
      }
    EXPECT_EQ(clipped, expected_clipped);
    EXPECT_GT(max_unclipped, 290);  // the core would read about 300 DN without the ADC's limit
    clipped_total += clipped;
  }
  EXPECT_GE(clipped_total, 3);   // a few core pixels per LED clip...
  EXPECT_LE(clipped_total, 3 * 9);  // ...not a plateau
  RecordProperty("clipped_pixels", clipped_total);
}

// Blooming (bloom()): a pixel holding 5 wells of charge ends as a vertical run of full pixels in
// its column; the column's charge is conserved, no pixel exceeds the well, other columns are
// untouched.
TEST(CameraRender, BloomingSpillsAlongTheColumnAndConservesCharge) {
  cv::Mat q(40, 9, CV_32FC1, cv::Scalar(10.0));
  q.at<float>(20, 4) = 5 * 255.0f;
  q.at<float>(21, 6) = 300.0f;  // 45 DN of excess
  const cv::Mat before = q.clone();
  bloom(q, 255.0);
  double max_q = 0;
  cv::minMaxLoc(q, nullptr, &max_q);
  EXPECT_LE(max_q, 255.0 + 1e-5);
  for (int c : {4, 6}) EXPECT_NEAR(cv::sum(q.col(c))[0], cv::sum(before.col(c))[0], 1e-3) << "column " << c;
  for (int c : {0, 1, 2, 3, 5, 7, 8}) EXPECT_EQ(cv::norm(q.col(c), before.col(c), cv::NORM_INF), 0.0);
  // Excess 4 W over neighbours holding 10 DN: four more full pixels (4 x 245 DN), a contiguous
  // run through row 20, and the last 40 DN at its ends; only full pixels pass charge on.
  int full_rows = 0, first = 40, last = -1;
  for (int r = 0; r < 40; ++r)
    if (q.at<float>(r, 4) > 255.0 - 1e-3) ++full_rows, first = std::min(first, r), last = std::max(last, r);
  EXPECT_EQ(full_rows, 5);
  EXPECT_EQ(last - first, 4);
  EXPECT_LE(first, 20);
  EXPECT_GE(last, 20);
  for (int r = 0; r < 40; ++r)
    if (r < first - 1 || r > last + 1) {
      EXPECT_EQ(q.at<float>(r, 4), 10.0f) << r;
    }
  // 45 DN of excess: one spill, half to each neighbour.
  EXPECT_NEAR(q.at<float>(21, 6), 255.0, 1e-5);
  EXPECT_NEAR(q.at<float>(20, 6), 32.5, 1e-4);
  EXPECT_NEAR(q.at<float>(22, 6), 32.5, 1e-4);

  // Rendered: a 4 x full-scale spot blooms into a vertical streak; the frame's charge stays the
  // light (background + the LEDs' flux), 16-bit so that the ADC does not clip the well.
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  std::mt19937 rng(2);
  CameraEffects fx;
  fx.noise_sigma = 0;
  fx.led_peak = 4 * 255;
  fx.spot_sigma_px = 1.6;
  fx.sixteen_bit = true;
  fx.blooming = true;
  FrameScene scene;
  scene.T_world_body_exposure = {{0.13, -0.21, 0.7}};
  const cv::Mat image = renderFrame(camera, platform, scene, fx, rng);
  const double light = fx.background * image.total() + 3 * fx.led_peak * 2 * M_PI * fx.spot_sigma_px * fx.spot_sigma_px;
  EXPECT_NEAR(cv::sum(image)[0] / 256, light, 1e-5 * light);
  const Eigen::Vector2d centre = projectWorldPoint(camera, ledWorld(platform, scene.T_world_body_exposure[0], 0));
  const int c0 = static_cast<int>(std::lround(centre.x())), r0 = static_cast<int>(std::lround(centre.y()));
  auto full = [&](int r, int c) { return image.at<uint16_t>(r, c) >= 254.9 * 256; };
  int vertical = 0, horizontal = 0;
  for (int d = -15; d <= 15; ++d) vertical += full(r0 + d, c0), horizontal += full(r0, c0 + d);
  fx.blooming = false;
  std::mt19937 rng2(2);
  const cv::Mat plain = renderFrame(camera, platform, scene, fx, rng2);
  int plain_vertical = 0;
  for (int d = -15; d <= 15; ++d) plain_vertical += plain.at<uint16_t>(r0 + d, c0) >= 254.9 * 256;
  EXPECT_GE(vertical, horizontal + 4);  // a streak along the column
  EXPECT_GE(vertical, plain_vertical + 4);
  RecordProperty("streak_px", vertical);
  RecordProperty("plain_px", plain_vertical);
}

// Vignetting: a spot at field angle theta (from the LED's camera-frame position) keeps
// 1 - a (1 - cos^4 theta) of its flux; the principal point keeps all of it.
TEST(CameraRender, VignettingFollowsCos4OfTheFieldAngle) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  CameraEffects fx;
  fx.noise_sigma = 0;
  fx.background = 0;
  fx.sixteen_bit = true;
  const mrpt::math::TPose2D T_world_body(0.85, 0.8, 0.4);
  FrameScene scene;
  scene.T_world_body_exposure = {T_world_body};
  auto spotFlux = [&](const cv::Mat& image, const Eigen::Vector2d& px) {
    const cv::Rect box(static_cast<int>(std::lround(px.x())) - 8, static_cast<int>(std::lround(px.y())) - 8, 17, 17);
    return cv::sum(image(box))[0] / 256;
  };
  std::mt19937 rng(1);
  const cv::Mat flat = renderFrame(camera, platform, scene, fx, rng);
  for (double a : {1.0, 0.5}) {
    fx.vignetting = a;
    const cv::Mat v = renderFrame(camera, platform, scene, fx, rng);
    for (int led = 0; led < 3; ++led) {
      const Eigen::Vector3d p_world = ledWorld(platform, T_world_body, led);
      const Eigen::Vector3d p_camera = camera.T_camera_world * p_world;
      const double cos_theta = p_camera.z() / p_camera.norm();
      const double expected = 1 - a * (1 - std::pow(cos_theta, 4));
      const Eigen::Vector2d px = projectWorldPoint(camera, p_world);
      EXPECT_NEAR(spotFlux(v, px) / spotFlux(flat, px), expected, 2e-4) << "a " << a << " LED " << led;
      if (a == 1.0) {
        EXPECT_LT(expected, 0.9);  // far enough out to matter (theta about 19 deg: 0.80-0.87)
      }
    }
  }
  const cv::Mat gain = vignettingGain(camera, 1.0);
  EXPECT_NEAR(gain.at<float>(238, 322), 1.0, 1e-5);  // the principal point (322.5, 238)
  EXPECT_LT(gain.at<float>(0, 0), 0.45);              // the corner, about 37 deg: cos^4 = 0.40
}

// Gain: the signal (background and spots) scales, the noise is added after it.
TEST(CameraRender, GainScalesTheSignalNotTheNoise) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  const data::Platform platform = ledPlatform();
  CameraEffects fx;
  fx.gain = 2.0;
  FrameScene scene;
  scene.T_world_body_exposure = {{0.0, 0.0, 0.0}};
  std::mt19937 rng(4);
  const cv::Mat a = renderFrame(camera, platform, scene, fx, rng);
  cv::Scalar mean, sd;
  cv::meanStdDev(a(cv::Rect(0, 0, 100, 100)), mean, sd);
  EXPECT_NEAR(mean[0], 2 * fx.background, 0.1);
  EXPECT_NEAR(sd[0], fx.noise_sigma, 0.05 * fx.noise_sigma);
}

TEST(CameraRender, RejectsBadScenes) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  data::Platform platform = ledPlatform();
  std::mt19937 rng(1);
  FrameScene scene;
  EXPECT_THROW(renderFrame(camera, platform, scene, {}, rng), std::invalid_argument);
  scene.T_world_body_exposure = {{0, 0, 0}};
  CameraEffects fx;
  fx.vignetting = 1.5;
  EXPECT_THROW(renderFrame(camera, platform, scene, fx, rng), std::invalid_argument);
  platform.led_positions_body_m.reset();
  EXPECT_THROW(renderFrame(camera, platform, scene, {}, rng), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::render
