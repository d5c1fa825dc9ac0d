#pragma once
// `camera.yaml` (OpenCV FileStorage): pinhole intrinsics with OpenCV's 5-coefficient
// distortion (k1 k2 p1 p2 k3) and the extrinsic T_camera_world (p_camera = T_camera_world *
// p_world; the world is the floor, z = 0, z up).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>

namespace omniloc::data {

struct CameraModel {
  int image_width = 0;
  int image_height = 0;
  Eigen::Matrix3d camera_matrix = Eigen::Matrix3d::Identity();
  Eigen::Matrix<double, 5, 1> distortion = Eigen::Matrix<double, 5, 1>::Zero();
  Eigen::Isometry3d T_camera_world = Eigen::Isometry3d::Identity();
};

CameraModel readCamera(const std::filesystem::path& path);
void writeCamera(const CameraModel& camera, const std::filesystem::path& path);

}  // namespace omniloc::data
