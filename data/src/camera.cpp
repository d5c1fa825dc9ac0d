#include <omniloc/data/camera.h>

#include <omniloc/data/error.h>

#include <Eigen/SVD>
#include <fmt/format.h>
#include <opencv2/core/eigen.hpp>

#include "yaml_fields.h"

namespace omniloc::data {

CameraModel readCamera(const std::filesystem::path& path) {
  detail::YamlFile yaml(path);
  CameraModel c;
  const double w = yaml.positive("image_width"), h = yaml.positive("image_height");
  if (w > 1e6) yaml.fail("image_width", fmt::format("implausibly large: {}", w));
  if (h > 1e6) yaml.fail("image_height", fmt::format("implausibly large: {}", h));
  c.image_width = static_cast<int>(w);
  c.image_height = static_cast<int>(h);
  if (c.image_width != w) yaml.fail("image_width", "must be an integer");
  if (c.image_height != h) yaml.fail("image_height", "must be an integer");
  c.camera_matrix = yaml.matrix("camera_matrix", 3, 3);
  const Eigen::Matrix3d& K = c.camera_matrix;
  if (!(K(0, 0) > 0 && K(1, 1) > 0) || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1)
    yaml.fail("camera_matrix", "must be [fx s cx; 0 fy cy; 0 0 1] with fx, fy > 0");
  c.distortion = yaml.matrix("distortion_coefficients", 1, 5).transpose();
  Eigen::Matrix4d T = yaml.matrix("T_camera_world", 4, 4);
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
      (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 0)
    yaml.fail("T_camera_world", "must be a rigid transform (orthonormal rotation, last row 0 0 0 1)");
  c.T_camera_world.matrix() = T;
  if (yaml.has("rolling_shutter_readout_s")) {
    c.rolling_shutter_readout_s = yaml.number("rolling_shutter_readout_s");
    if (!(c.rolling_shutter_readout_s >= 0 && c.rolling_shutter_readout_s < 1))
      yaml.fail("rolling_shutter_readout_s", fmt::format("must be in [0, 1) s: {}", c.rolling_shutter_readout_s));
  }
  return c;
}

void writeCamera(const CameraModel& c, const std::filesystem::path& path) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError(path.string(), 0, "", "cannot write file");
  cv::Mat K, D, T;
  cv::eigen2cv(c.camera_matrix, K);
  Eigen::Matrix<double, 1, 5> d = c.distortion.transpose();
  cv::eigen2cv(d, D);
  Eigen::Matrix4d Tm = c.T_camera_world.matrix();
  cv::eigen2cv(Tm, T);
  fs << "image_width" << c.image_width << "image_height" << c.image_height;
  fs << "camera_matrix" << K << "distortion_coefficients" << D << "T_camera_world" << T;
  if (c.rolling_shutter_readout_s != 0.0) fs << "rolling_shutter_readout_s" << c.rolling_shutter_readout_s;
}

}  // namespace omniloc::data
