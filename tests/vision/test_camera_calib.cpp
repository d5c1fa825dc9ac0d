#include <omniloc/data/camera.h>
#include <omniloc/data/error.h>
#include <omniloc/render/camera_render.h>
#include <omniloc/vision/camera_calib.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <random>

#include <opencv2/imgcodecs.hpp>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "support/temp_dir.h"

namespace omniloc::vision {
namespace {

// Board poses in front of the camera: 0.55-0.85 m away, tilted up to ~30 deg, spread over
// the image so that the distortion is observed.
std::vector<Eigen::Isometry3d> boardPoses(const render::BoardRender& b) {
  std::vector<Eigen::Isometry3d> poses;
  const Eigen::Vector3d centre_board((b.inner_cols - 1) * b.square_m / 2, (b.inner_rows - 1) * b.square_m / 2, 0);
  const double deg = M_PI / 180;
  const double spec[][6] = {  // ax, ay, az [deg], x, y, z [m] of the board centre
      {0, 0, 0, 0, 0, 0.7},          {25, 0, 5, 0, 0, 0.7},       {-25, 0, -5, 0, 0, 0.7},
      {0, 25, 10, 0, 0, 0.7},        {0, -25, -10, 0, 0, 0.7},    {15, 15, 0, -0.2, -0.12, 0.75},
      {-15, 15, 20, 0.2, -0.12, 0.75}, {15, -15, -20, -0.2, 0.12, 0.75}, {-15, -15, 0, 0.2, 0.12, 0.75},
      {10, 20, 30, 0.05, 0.02, 0.55}, {-20, -10, -30, -0.05, -0.02, 0.85}, {30, 5, 90, 0, 0, 0.8}};
  for (const auto& p : spec) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(p[0] * deg, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(p[1] * deg, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(p[2] * deg, Eigen::Vector3d::UnitZ())).toRotationMatrix();
    T.translation() = Eigen::Vector3d(p[3], p[4], p[5]) - T.linear() * centre_board;
    poses.push_back(T);
  }
  return poses;
}

// camera-calib on rendered board images recovers the intrinsics it rendered.
TEST(CameraCalib, RecoversRenderedIntrinsics) {
  const data::CameraModel truth = render::defaultCeilingCamera(0.3);
  render::BoardRender b;
  std::mt19937 rng(14);
  std::vector<cv::Mat> images;
  std::vector<std::string> names;
  for (const Eigen::Isometry3d& T : boardPoses(b)) {
    images.push_back(render::renderChessboard(truth, T, b, rng));
    names.push_back(fmt::format("board-{:02d}.png", names.size()));
  }
  images.push_back(cv::Mat(480, 640, CV_8U, cv::Scalar(110)));  // no board in view
  names.push_back("empty.png");
  const IntrinsicsResult r = calibrateIntrinsics(images, names, {b.inner_cols, b.inner_rows, b.square_m});
  ASSERT_EQ(r.rejected, std::vector<std::string>{"empty.png"});
  EXPECT_EQ(r.used.size(), 12u);
  const Eigen::Matrix3d& K = r.camera.camera_matrix;
  const Eigen::Matrix3d& Kt = truth.camera_matrix;
  fmt::print("rms {:.4f} px; fx {:.3f} ({:.3f}) fy {:.3f} ({:.3f}) cx {:.3f} ({:.3f}) cy {:.3f} ({:.3f})\n", r.rms_px,
             K(0, 0), Kt(0, 0), K(1, 1), Kt(1, 1), K(0, 2), Kt(0, 2), K(1, 2), Kt(1, 2));
  fmt::print("distortion {:.5f} {:.5f} {:.5f} {:.5f} {:.5f} (truth {:.5f} {:.5f} {:.5f} {:.5f} {:.5f})\n",
             r.camera.distortion[0], r.camera.distortion[1], r.camera.distortion[2], r.camera.distortion[3],
             r.camera.distortion[4], truth.distortion[0], truth.distortion[1], truth.distortion[2],
             truth.distortion[3], truth.distortion[4]);
  EXPECT_LT(r.rms_px, 0.1);
  EXPECT_NEAR(K(0, 0), Kt(0, 0), 0.003 * Kt(0, 0));
  EXPECT_NEAR(K(1, 1), Kt(1, 1), 0.003 * Kt(1, 1));
  EXPECT_NEAR(K(0, 2), Kt(0, 2), 1.5);
  EXPECT_NEAR(K(1, 2), Kt(1, 2), 1.5);
  EXPECT_NEAR(r.camera.distortion[0], truth.distortion[0], 0.005);
  EXPECT_NEAR(r.camera.distortion[1], truth.distortion[1], 0.01);
  EXPECT_NEAR(r.camera.distortion[2], truth.distortion[2], 0.0005);
  EXPECT_NEAR(r.camera.distortion[3], truth.distortion[3], 0.0005);
  EXPECT_EQ(r.camera.distortion[4], 0.0);  // k3 fixed

  // The same images and floor points through `omniloc camera-calib`.
  test::TempDir dir;
  std::string args;
  for (size_t i = 0; i < images.size(); ++i) {
    ASSERT_TRUE(cv::imwrite((dir.path() / names[i]).string(), images[i]));
    args += " " + (dir.path() / names[i]).string();
  }
  std::string csv = "x,y,z,u,v\n";
  for (double x : {-1.0, 0.0, 1.0})
    for (double y : {-0.8, 0.8}) {
      const Eigen::Vector2d px = render::projectWorldPoint(truth, {x, y, 0.0});
      csv += fmt::format("{},{},0,{:.6f},{:.6f}\n", x, y, px.x(), px.y());
    }
  const auto floor = dir.write("floor.csv", csv);
  const std::string cmd = std::string(OMNILOC_BINARY) + " camera-calib --images" + args +
                          " --board 9x6 --square 0.04 --floor-points " + floor.string() + " --out " +
                          (dir.path() / "camera.yaml").string() + " > " + (dir.path() / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::cout << std::ifstream(dir.path() / "log.txt").rdbuf();
  const data::CameraModel written = data::readCamera(dir.path() / "camera.yaml");
  EXPECT_LT((written.camera_matrix - K).norm(), 1e-6);  // PNG round trip is lossless
  EXPECT_NEAR(written.T_camera_world.translation().z(), truth.T_camera_world.translation().z(), 0.02);
  const double rot_deg =
      Eigen::AngleAxisd(written.T_camera_world.linear() * truth.T_camera_world.linear().transpose()).angle() * 180 / M_PI;
  EXPECT_LT(rot_deg, 0.2);  // exact floor pixels, estimated intrinsics
}

TEST(CameraCalib, ExtrinsicFromFloorPoints) {
  const data::CameraModel truth = render::defaultCeilingCamera(0.3);
  std::vector<FloorPoint> points;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.1);
  for (double x : {-1.0, 0.0, 1.0})
    for (double y : {-0.8, 0.8}) {
      const Eigen::Vector3d p(x, y, 0.0);
      points.push_back({p, render::projectWorldPoint(truth, p) + Eigen::Vector2d(noise(rng), noise(rng))});
    }
  data::CameraModel intrinsics = truth;
  intrinsics.T_camera_world = Eigen::Isometry3d::Identity();
  const ExtrinsicResult r = solveExtrinsic(intrinsics, points);
  const Eigen::Isometry3d E = r.T_camera_world * truth.T_camera_world.inverse();
  const double rot_deg = Eigen::AngleAxisd(E.linear()).angle() * 180 / M_PI;
  const double centre_mm = 1e3 * (r.T_camera_world.inverse().translation() - truth.T_camera_world.inverse().translation()).norm();
  fmt::print("extrinsic: rms {:.3f} px, rotation error {:.4f} deg, camera centre error {:.2f} mm\n", r.rms_px, rot_deg, centre_mm);
  EXPECT_LT(r.rms_px, 0.3);
  EXPECT_LT(rot_deg, 0.1);
  EXPECT_LT(centre_mm, 10.0);
  // Without pixel noise the extrinsic is exact.
  for (FloorPoint& p : points) p.px = render::projectWorldPoint(truth, p.p_world);
  const ExtrinsicResult exact = solveExtrinsic(intrinsics, points);
  EXPECT_LT(exact.rms_px, 1e-6);
  EXPECT_LT((exact.T_camera_world.matrix() - truth.T_camera_world.matrix()).norm(), 1e-6);
  EXPECT_THROW(solveExtrinsic(intrinsics, {points.begin(), points.begin() + 3}), std::invalid_argument);
}

TEST(CameraCalib, FloorPointsFileErrors) {
  test::TempDir dir;
  const auto good = dir.write("ok.csv", "x,y,z,u,v\n0,0,0,1,2\n1,0,0,3,4\n0,1,0,5,6\n1,1,0,7,8\n");
  EXPECT_EQ(readFloorPoints(good).size(), 4u);
  const auto bad = dir.write("bad.csv", "x,y,z,u,v\n0,0,0,1,2\n1,0,0,3,4\n0,1,0,5,q6\n1,1,0,7,8\n");
  test::expectError<data::InputError>([&] { readFloorPoints(bad); },
                                      bad.string() + ":4: v: not a finite number: \"q6\"");
  // Found while writing the floor_points fuzz target: a trailing comma was read as 5 fields.
  const auto trailing = dir.write("trailing.csv", "x,y,z,u,v\n0,0,0,1,2\n1,0,0,3,4,\n0,1,0,5,6\n1,1,0,7,8\n");
  test::expectError<data::InputError>([&] { readFloorPoints(trailing); },
                                      trailing.string() + ":3: expected 5 fields, got 6");
  const auto few = dir.write("few.csv", "x,y,z,u,v\n0,0,0,1,2\n");
  test::expectError<data::InputError>([&] { readFloorPoints(few); },
                                      few.string() + ": 1 points; the extrinsic needs at least 4");
}

}  // namespace
}  // namespace omniloc::vision
