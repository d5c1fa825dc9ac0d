#include <omniloc/data/camera.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/render/camera_render.h>

#include <cmath>

#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

// `omniloc sim` with video: video.mkv decodes with as many frames as frames.csv lists (the
// dropped ones, named in truth.json, are gaps in the frame index), at the camera size; a second
// run with the same seed decodes to the same pixels.
TEST(SimVideo, VideoOpensWithTheFrameCountOfFramesCsv) {
  test::TempDir dir, again;
  for (const auto& d : {dir.path(), again.path()}) {
    const std::string cmd = std::string(OMNILOC_BINARY) + " sim --scenario circle --seed 5 --duration 3 --out " +
                            d.string() + " > /dev/null 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0);
  }
  const data::FrameLog frames = data::readFrames(dir.path() / "frames.csv");
  const data::CameraModel camera = data::readCamera(dir.path() / "camera.yaml");
  const nlohmann::json truth = nlohmann::json::parse(std::ifstream(dir.path() / "truth.json"));
  ASSERT_GT(frames.size(), 60u);
  EXPECT_EQ(static_cast<size_t>(frames.frame.back() + 1), frames.size() + truth["dropped_frames"].size());
  cv::VideoCapture video((dir.path() / "video.mkv").string()), video2((again.path() / "video.mkv").string());
  ASSERT_TRUE(video.isOpened());
  ASSERT_TRUE(video2.isOpened());
  size_t decoded = 0, differing = 0;
  cv::Mat image, image2;
  double brightest = 0;
  while (video.read(image)) {
    ++decoded;
    if (!video2.read(image2) || cv::norm(image, image2, cv::NORM_INF) != 0) ++differing;
    EXPECT_EQ(image.cols, camera.image_width);
    EXPECT_EQ(image.rows, camera.image_height);
    double lo, hi;
    cv::minMaxLoc(image.reshape(1), &lo, &hi);
    brightest = std::max(brightest, hi);
  }
  EXPECT_EQ(decoded, frames.size());
  EXPECT_EQ(differing, 0u);
  EXPECT_GT(brightest, 100.0);  // LED spots are there
}

// Background-subtracted intensity centroid in a 9 x 9 window around `guess`.
Eigen::Vector2d centroid(const cv::Mat& gray, const Eigen::Vector2d& guess, double background) {
  const int c0 = static_cast<int>(std::lround(guess.x())), r0 = static_cast<int>(std::lround(guess.y()));
  double s = 0, su = 0, sv = 0;
  for (int r = r0 - 4; r <= r0 + 4; ++r)
    for (int c = c0 - 4; c <= c0 + 4; ++c) {
      const double w = gray.at<uint8_t>(r, c) - background;
      s += w, su += w * c, sv += w * r;
    }
  return {su / s, sv / s};
}

// Without sensor noise, the LEDs in the decoded video of the platform at rest (the first
// 0.5 s of `square`) sit within 0.05 px of the projection of the true pose; and the vision
// tracker, run on the whole simulated folder with truth.json's camera offset, follows
// groundtruth.tum on the encoder clock.
TEST(SimVideo, LedsAtTheirProjectionsAndTrackerFollowsTruth) {
  test::TempDir dir;
  const auto cfg = dir.write("quiet.yaml", "camera_noise: 0\n");
  const auto out = dir.path() / "sq";
  ASSERT_EQ(std::system((std::string(OMNILOC_BINARY) + " sim --scenario square --seed 4 --duration 3 --config " +
                         cfg.string() + " --out " + out.string() + " > /dev/null 2>&1").c_str()), 0);
  const data::FrameLog frames = data::readFrames(out / "frames.csv");
  const data::CameraModel camera = data::readCamera(out / "camera.yaml");
  const data::Platform platform = data::readPlatform(out / "platform.yaml");
  const data::Trajectory truth = data::readTum(out / "groundtruth.tum");
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(out / "truth.json"));
  const double offset = j["camera_time_offset_s"].get<double>();
  cv::VideoCapture video((out / "video.mkv").string());
  ASSERT_TRUE(video.isOpened());
  cv::Mat image, gray;
  double worst = 0;
  int checked = 0;
  for (size_t k = 0; k < frames.size() && video.read(image); ++k) {
    const double t = frames.t_camera_s[k] + offset;
    if (t > 0.45) break;  // at rest until 0.5 s
    if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY); else gray = image;
    mrpt::math::TPose2D pose;
    ASSERT_TRUE(data::interpolate(truth, t, pose));
    for (int led = 0; led < 3; ++led) {
      const Eigen::Vector2d p = render::projectWorldPoint(camera, render::ledWorld(platform, pose, led));
      worst = std::max(worst, (centroid(gray, p, render::CameraEffects{}.background) - p).norm());
      ++checked;
    }
  }
  EXPECT_GE(checked, 30);
  EXPECT_LT(worst, 0.012);  // measured 0.0093 px

  const auto tum = dir.path() / "camera.tum";
  ASSERT_EQ(std::system((std::string(OMNILOC_BINARY) + " track " + out.string() + " --out " + tum.string() +
                         " --time-offset " + std::to_string(offset) + " > /dev/null 2>&1").c_str()), 0);
  const data::Trajectory track = data::readTum(tum);
  EXPECT_GT(track.size(), frames.size() * 9 / 10);
  double se = 0;
  for (size_t i = 0; i < track.size(); ++i) {
    mrpt::math::TPose2D pose;
    ASSERT_TRUE(data::interpolate(truth, track.t_s[i], pose));
    se += std::pow(track.T_world_body[i].x - pose.x, 2) + std::pow(track.T_world_body[i].y - pose.y, 2);
  }
  const double rmse = std::sqrt(se / static_cast<double>(track.size()));
  EXPECT_LT(rmse, 9e-6);  // measured 0.0067 mm (the 3 s spin at rest and turning)
  std::printf("[sim] video: worst LED centroid %.4f px at rest (noise 0); tracker rmse %.4f mm over %zu frames\n", worst,
              rmse * 1e3, track.size());
}

}  // namespace
}  // namespace omniloc
