// MRPT rawlog export read back with MRPT's own API.
#include <omniloc/replay/rawlog.h>

#include <mrpt/img/CImage.h>
#include <mrpt/obs/CObservationImage.h>
#include <mrpt/obs/CObservationOdometry.h>
#include <mrpt/obs/CRawlog.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

TEST(Rawlog, MrptReadsBackOdometryAndImagesInTimeOrder) {
  test::TempDir dir;
  data::Trajectory odo;
  for (int k = 0; k < 5; ++k) odo.push_back(10.0 + 0.01 * k, {0.1 * k, -0.05 * k, 0.02 * k});
  data::FrameLog frames;
  frames.frame = {7, 9};
  frames.t_camera_s = {9.995, 10.015};  // + offset 0.01: 10.005 and 10.025
  std::filesystem::create_directories(dir.path() / "replay_Images");
  std::vector<std::string> files;
  for (size_t k = 0; k < 2; ++k) {
    cv::Mat img(48, 64, CV_8UC1, cv::Scalar(static_cast<double>(40 * (k + 1))));
    files.push_back("frame_" + std::to_string(frames.frame[k]) + ".png");
    ASSERT_TRUE(cv::imwrite((dir.path() / "replay_Images" / files.back()).string(), img));
  }
  data::CameraModel cam;
  cam.image_width = 64, cam.image_height = 48;
  cam.camera_matrix << 50, 0, 32, 0, 51, 24, 0, 0, 1;
  cam.distortion(0) = -0.1;
  const std::filesystem::path path = dir.path() / "replay.rawlog";
  replay::writeRawlog(odo, frames, 0.01, cam, files, path);

  mrpt::obs::CRawlog log;
  ASSERT_TRUE(log.loadFromRawLogFile(path.string()));
  ASSERT_EQ(log.size(), 7u);
  mrpt::img::CImage::setImagesPathBase((dir.path() / "replay_Images").string());
  const std::vector<int> expected_kind = {0, 1, 0, 0, 1, 0, 0};  // 0 odometry, 1 image, by time
  size_t o = 0, f = 0;
  double last_t = 0;
  for (size_t i = 0; i < log.size(); ++i) {
    const mrpt::obs::CObservation::Ptr obs = log.getAsObservation(i);
    const double t = mrpt::Clock::toDouble(obs->timestamp);
    EXPECT_GE(t, last_t);
    last_t = t;
    if (auto od = std::dynamic_pointer_cast<mrpt::obs::CObservationOdometry>(obs)) {
      EXPECT_EQ(expected_kind[i], 0) << i;
      EXPECT_EQ(od->sensorLabel, "ODOMETRY");
      EXPECT_NEAR(t, odo.t_s[o], 1e-6);
      EXPECT_NEAR(od->odometry.x(), odo.T_world_body[o].x, 1e-12);
      EXPECT_NEAR(od->odometry.y(), odo.T_world_body[o].y, 1e-12);
      EXPECT_NEAR(od->odometry.phi(), odo.T_world_body[o].phi, 1e-12);
      ++o;
    } else if (auto im = std::dynamic_pointer_cast<mrpt::obs::CObservationImage>(obs)) {
      EXPECT_EQ(expected_kind[i], 1) << i;
      EXPECT_EQ(im->sensorLabel, "CEILING_CAMERA");
      EXPECT_NEAR(t, frames.t_camera_s[f] + 0.01, 1e-6);
      EXPECT_TRUE(im->image.isExternallyStored());
      EXPECT_EQ(im->image.getExternalStorageFile(), files[f]);
      EXPECT_EQ(im->image.getWidth(), 64u);  // loads the PNG
      EXPECT_EQ(static_cast<int>(*im->image(3, 3)), static_cast<int>(40 * (f + 1)));
      EXPECT_DOUBLE_EQ(im->cameraParams.fy(), 51.0);
      EXPECT_DOUBLE_EQ(im->cameraParams.dist[0], -0.1);
      ++f;
    } else {
      ADD_FAILURE() << "unexpected observation class at " << i;
    }
  }
  EXPECT_EQ(o, 5u);
  EXPECT_EQ(f, 2u);
}

}  // namespace
}  // namespace omniloc
