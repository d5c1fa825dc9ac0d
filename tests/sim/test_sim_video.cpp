#include <omniloc/data/camera.h>
#include <omniloc/data/frames.h>

#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/videoio.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

// `omniloc sim` with video: video.mkv decodes with as many frames as frames.csv lists (the
// dropped ones, named in truth.json, are gaps in the frame index), at the camera size.
TEST(SimVideo, VideoOpensWithTheFrameCountOfFramesCsv) {
  test::TempDir dir;
  const std::string cmd = std::string(OMNILOC_BINARY) + " sim --scenario circle --seed 5 --duration 3 --out " +
                          dir.path().string() + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const data::FrameLog frames = data::readFrames(dir.path() / "frames.csv");
  const data::CameraModel camera = data::readCamera(dir.path() / "camera.yaml");
  const nlohmann::json truth = nlohmann::json::parse(std::ifstream(dir.path() / "truth.json"));
  ASSERT_GT(frames.size(), 60u);
  EXPECT_EQ(static_cast<size_t>(frames.frame.back() + 1), frames.size() + truth["dropped_frames"].size());
  cv::VideoCapture video((dir.path() / "video.mkv").string());
  ASSERT_TRUE(video.isOpened());
  size_t decoded = 0;
  cv::Mat image;
  double brightest = 0;
  while (video.read(image)) {
    ++decoded;
    EXPECT_EQ(image.cols, camera.image_width);
    EXPECT_EQ(image.rows, camera.image_height);
    double lo, hi;
    cv::minMaxLoc(image.reshape(1), &lo, &hi);
    brightest = std::max(brightest, hi);
  }
  EXPECT_EQ(decoded, frames.size());
  EXPECT_GT(brightest, 100.0);  // LED spots are there
}

}  // namespace
}  // namespace omniloc
