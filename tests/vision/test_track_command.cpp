// End to end: a rendered FFV1 video in a dataset folder through `omniloc track`.
#include <omniloc/data/calibration.h>
#include <omniloc/data/camera.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/render/camera_render.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "sequence.h"
#include "support/temp_dir.h"

namespace omniloc {
namespace {

constexpr double kOffset = 0.25;  // t_encoder - t_camera

// 120 frames at 30 fps, frames 40-44 dropped, LED 2 hidden on frames 60-74; returns the folder.
void writeDataset(const std::filesystem::path& dir, int listed_frames_delta = 0, int count = 120) {
  data::Platform platform = test::ledPlatform();
  platform.wheel_radius_m = 0.05;
  platform.half_base_m = 0.2;
  platform.encoder_counts_per_rev = 2048;
  platform.encoder_bits = 16;
  data::writePlatform(platform, dir / "platform.yaml");
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  data::writeCamera(camera, dir / "camera.yaml");
  cv::VideoWriter writer((dir / "video.mkv").string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
                         30, cv::Size(camera.image_width, camera.image_height), false);
  ASSERT_TRUE(writer.isOpened());
  data::FrameLog frames;
  render::CameraEffects fx;
  std::mt19937 rng(77);
  for (int k = 0; k < count; ++k) {
    if (k >= 40 && k < 45) continue;
    const double t = 5.0 + k / 30.0;
    render::FrameScene s = test::sceneAt(t);
    if (k >= 60 && k < 75) s.led_visible[1] = false;
    writer.write(render::renderFrame(camera, platform, s, fx, rng));
    frames.frame.push_back(k);
    frames.t_camera_s.push_back(t);
  }
  writer.release();
  std::ofstream(dir / "encoders.csv") << "t,enc1,enc2,enc3,enc4\n5.0,0,0,0,0\n9.0,0,0,0,0\n";
  for (int i = 0; i < -listed_frames_delta; ++i) frames.frame.pop_back(), frames.t_camera_s.pop_back();
  data::writeFrames(frames, dir / "frames.csv");
}

TEST(TrackCommand, TracksARenderedVideoOnTheEncoderClock) {
  test::TempDir dir;
  writeDataset(dir.path());
  const std::string cmd = std::string(OMNILOC_BINARY) + " track " + dir.path().string() + " --out " +
                          (dir.path() / "out/camera.tum").string() + " --time-offset 0.25 --log " +
                          (dir.path() / "track.csv").string() + " > " + (dir.path() / "stdout.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::cout << std::ifstream(dir.path() / "stdout.txt").rdbuf();
  const data::Trajectory tr = data::readTum(dir.path() / "out/camera.tum");
  EXPECT_EQ(tr.size(), 115u);  // every delivered frame, including the 15 with one LED hidden
  double se = 0, sh = 0;
  for (size_t i = 0; i < tr.size(); ++i) {
    const mrpt::math::TPose2D truth = test::truthAt(tr.t_s[i] - kOffset);
    se += std::pow(tr.T_world_body[i].x - truth.x, 2) + std::pow(tr.T_world_body[i].y - truth.y, 2);
    sh += std::pow(std::remainder(tr.T_world_body[i].phi - truth.phi, 2 * M_PI) * 180 / M_PI, 2);
  }
  const double ate = std::sqrt(se / static_cast<double>(tr.size())), heading = std::sqrt(sh / static_cast<double>(tr.size()));
  RecordProperty("ate_mm", std::to_string(ate * 1e3));
  RecordProperty("heading_deg", std::to_string(heading));
  EXPECT_LT(ate, 1e-4);
  EXPECT_LT(heading, 0.02);
  std::ifstream log(dir.path() / "track.csv");
  std::string line;
  int rows = 0, two = 0;
  std::getline(log, line);
  EXPECT_EQ(line.substr(0, 24), "frame,t_camera,status,x,");
  while (std::getline(log, line)) ++rows, two += line.find(",two_leds,") != std::string::npos;
  EXPECT_EQ(rows, 115);
  EXPECT_EQ(two, 15);

  // replay writes the same camera.tum, shifted by the calibrated offset.
  data::Calibration calib;
  calib.wheel_radii_m = {0.05, 0.05, 0.05, 0.05};
  calib.half_base_m = 0.2;
  calib.camera_time_offset_s = kOffset;
  data::writeCalibration(calib, dir.path() / "calib.yaml");
  const std::string replay = std::string(OMNILOC_BINARY) + " replay " + dir.path().string() + " --calib " +
                             (dir.path() / "calib.yaml").string() + " --out " + (dir.path() / "replay").string() +
                             " > /dev/null 2>&1";
  ASSERT_EQ(std::system(replay.c_str()), 0);
  const data::Trajectory again = data::readTum(dir.path() / "replay/camera.tum");
  ASSERT_EQ(again.size(), tr.size());
  for (size_t i = 0; i < tr.size(); ++i) {
    EXPECT_NEAR(again.t_s[i], tr.t_s[i], 1e-9);
    EXPECT_NEAR(again.T_world_body[i].x, tr.T_world_body[i].x, 1e-9);
  }
}

TEST(TrackCommand, FrameCountMismatchIsAnErrorNamingTheFile) {
  test::TempDir dir;
  writeDataset(dir.path(), -1, 20);  // frames.csv lists one frame fewer than the video holds
  const std::string err = (dir.path() / "stderr.txt").string();
  const std::string cmd = std::string(OMNILOC_BINARY) + " track " + dir.path().string() + " --out " +
                          (dir.path() / "camera.tum").string() + " > /dev/null 2> " + err;
  EXPECT_NE(std::system(cmd.c_str()), 0);
  std::stringstream ss;
  ss << std::ifstream(err).rdbuf();
  EXPECT_EQ(ss.str(), "omniloc: error: " + (dir.path() / "frames.csv").string() +
                          ":20: frame: video.mkv has more frames than the 19 listed\n");
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "camera.tum"));
}

}  // namespace
}  // namespace omniloc
