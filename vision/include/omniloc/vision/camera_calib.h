#pragma once
// Camera set-up: intrinsics from chessboard images (OpenCV calibrateCamera, 5-coefficient
// distortion k1 k2 p1 p2 k3) and the extrinsic T_camera_world from known floor points
// (solvePnP, p_camera = T_camera_world * p_world, world = floor, z up).
//
// `floor_points.csv`: header `x,y,z,u,v`; a world point [m] (usually z = 0) and its pixel
// (OpenCV convention, pixel centres at integers); at least four points, not all collinear.

#include <omniloc/data/camera.h>

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace omniloc::vision {

struct ChessboardSpec {
  int inner_cols = 9, inner_rows = 6;  // inner corners
  double square_m = 0.04;
};

struct IntrinsicsResult {
  data::CameraModel camera;                 // T_camera_world left at identity
  double rms_px = 0;                        // overall reprojection RMS
  std::vector<std::string> used;            // images with a board, in input order
  std::vector<double> per_image_rms_px;     // one per used image
  std::vector<std::string> rejected;        // images without a detected board
};

// images[i] named names[i] (for messages); all of one size. Throws data::InputError naming
// an image of another size, and std::invalid_argument with fewer than 3 usable boards.
IntrinsicsResult calibrateIntrinsics(const std::vector<cv::Mat>& images,
                                     const std::vector<std::string>& names,
                                     const ChessboardSpec& board, bool fix_k3 = true);

struct FloorPoint {
  Eigen::Vector3d p_world = Eigen::Vector3d::Zero();
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
};

// Reads floor_points.csv; throws data::InputError (file:line: field: reason).
std::vector<FloorPoint> readFloorPoints(const std::filesystem::path& path);

struct ExtrinsicResult {
  Eigen::Isometry3d T_camera_world = Eigen::Isometry3d::Identity();
  double rms_px = 0;
  std::vector<double> errors_px;  // per point
};

// Needs >= 4 points; throws std::invalid_argument otherwise or when solvePnP fails.
ExtrinsicResult solveExtrinsic(const data::CameraModel& intrinsics, const std::vector<FloorPoint>& points);

}  // namespace omniloc::vision
