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

TEST(CameraRender, RejectsBadScenes) {
  const data::CameraModel camera = defaultCeilingCamera(0.3);
  data::Platform platform = ledPlatform();
  std::mt19937 rng(1);
  FrameScene scene;
  EXPECT_THROW(renderFrame(camera, platform, scene, {}, rng), std::invalid_argument);
  scene.T_world_body_exposure = {{0, 0, 0}};
  platform.led_positions_body_m.reset();
  EXPECT_THROW(renderFrame(camera, platform, scene, {}, rng), std::invalid_argument);
}

}  // namespace
}  // namespace omniloc::render
