#pragma once
// `camera.yaml` (OpenCV FileStorage): pinhole intrinsics with OpenCV's 5-coefficient
// distortion (k1 k2 p1 p2 k3) and the extrinsic T_camera_world (p_camera = T_camera_world *
// p_world; the world is the floor, z = 0, z up).
// Rolling shutter (optional `rolling_shutter_readout_s`, 0 = global shutter): row v is exposed
// readout_s / image_height after row v - 1, and a frame's timestamp is the exposure middle of
// the middle row, so row v's exposure middle is t_frame + (v - (image_height - 1) / 2) *
// readout_s / image_height (v in pixels, 0 = top row).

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
  double rolling_shutter_readout_s = 0.0;  // first to last row; 0 = global shutter

  // Exposure middle of pixel row v relative to the frame's timestamp [s].
  double rowTimeOffset(double v_px) const {
    return rolling_shutter_readout_s == 0.0 ? 0.0
                                            : (v_px - 0.5 * (image_height - 1)) * rolling_shutter_readout_s / image_height;
  }
};

CameraModel readCamera(const std::filesystem::path& path);
void writeCamera(const CameraModel& camera, const std::filesystem::path& path);

}  // namespace omniloc::data
