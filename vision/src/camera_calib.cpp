#include <omniloc/vision/camera_calib.h>

#include <omniloc/data/error.h>

#include <Eigen/Geometry>
#include <cmath>
#include <fstream>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

namespace omniloc::vision {

IntrinsicsResult calibrateIntrinsics(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                                     const ChessboardSpec& board, bool fix_k3) {
  if (images.size() != names.size()) throw std::invalid_argument("calibrateIntrinsics: one name per image");
  if (images.empty()) throw std::invalid_argument("calibrateIntrinsics: no images");
  const cv::Size pattern(board.inner_cols, board.inner_rows);
  std::vector<cv::Point3f> object;
  for (int r = 0; r < board.inner_rows; ++r)
    for (int c = 0; c < board.inner_cols; ++c)
      object.emplace_back(static_cast<float>(c * board.square_m), static_cast<float>(r * board.square_m), 0.f);
  IntrinsicsResult result;
  std::vector<std::vector<cv::Point3f>> objects;
  std::vector<std::vector<cv::Point2f>> corners_all;
  const cv::Size size = images[0].size();
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].size() != size)
      throw data::InputError(names[i], 0, "", fmt::format("{}x{} image, the first is {}x{}", images[i].cols,
                                                          images[i].rows, size.width, size.height));
    cv::Mat gray;
    if (images[i].channels() == 3) cv::cvtColor(images[i], gray, cv::COLOR_BGR2GRAY);
    else gray = images[i];
    if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U, 1.0 / 256);
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(gray, pattern, corners,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      result.rejected.push_back(names[i]);
      continue;
    }
    cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-4));
    objects.push_back(object);
    corners_all.push_back(corners);
    result.used.push_back(names[i]);
  }
  if (objects.size() < 3)
    throw std::invalid_argument(fmt::format("camera-calib: a {}x{} chessboard was found in {} of {} images; need 3",
                                            board.inner_cols, board.inner_rows, objects.size(), images.size()));
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  result.rms_px = cv::calibrateCamera(objects, corners_all, size, K, D, rvecs, tvecs,
                                      fix_k3 ? cv::CALIB_FIX_K3 : 0);
  for (size_t i = 0; i < objects.size(); ++i) {
    std::vector<cv::Point2f> proj;
    cv::projectPoints(objects[i], rvecs[i], tvecs[i], K, D, proj);
    double s = 0;
    for (size_t k = 0; k < proj.size(); ++k) {
      const cv::Point2f d = proj[k] - corners_all[i][k];
      s += d.dot(d);
    }
    result.per_image_rms_px.push_back(std::sqrt(s / static_cast<double>(proj.size())));
  }
  result.camera.image_width = size.width;
  result.camera.image_height = size.height;
  cv::cv2eigen(K, result.camera.camera_matrix);
  for (int k = 0; k < 5; ++k) result.camera.distortion[k] = D.at<double>(0, k);
  return result;
}

std::vector<FloorPoint> readFloorPoints(const std::filesystem::path& path) {
  std::ifstream in(path);
  const std::string file = path.string();
  if (!in) throw data::InputError(file, 0, "", "cannot open file");
  std::string line;
  if (!std::getline(in, line)) throw data::InputError(file, 1, "header", "empty file");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != "x,y,z,u,v") throw data::InputError(file, 1, "header", fmt::format("expected \"x,y,z,u,v\", got \"{}\"", line));
  std::vector<FloorPoint> points;
  const char* names[5] = {"x", "y", "z", "u", "v"};
  for (int number = 2; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> fields;  // a trailing comma makes an empty last field
    for (size_t start = 0;;) {
      const size_t comma = line.find(',', start);
      fields.push_back(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (fields.size() != 5)
      throw data::InputError(file, number, "", fmt::format("expected 5 fields, got {}", fields.size()));
    double v[5];
    for (int k = 0; k < 5; ++k) {
      size_t used = 0;
      try {
        v[k] = std::stod(fields[static_cast<size_t>(k)], &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used == 0 || used != fields[static_cast<size_t>(k)].size() || !std::isfinite(v[k]))
        throw data::InputError(file, number, names[k], fmt::format("not a finite number: \"{}\"", fields[static_cast<size_t>(k)]));
    }
    points.push_back({Eigen::Vector3d(v[0], v[1], v[2]), Eigen::Vector2d(v[3], v[4])});
  }
  if (points.size() < 4)
    throw data::InputError(file, 0, "", fmt::format("{} points; the extrinsic needs at least 4", points.size()));
  return points;
}

ExtrinsicResult solveExtrinsic(const data::CameraModel& intrinsics, const std::vector<FloorPoint>& points) {
  if (points.size() < 4) throw std::invalid_argument("solveExtrinsic: needs at least 4 floor points");
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (const FloorPoint& p : points) {
    object.emplace_back(p.p_world.x(), p.p_world.y(), p.p_world.z());
    image.emplace_back(p.px.x(), p.px.y());
  }
  cv::Mat K, D;
  cv::eigen2cv(intrinsics.camera_matrix, K);
  Eigen::Matrix<double, 1, 5> d = intrinsics.distortion.transpose();
  cv::eigen2cv(d, D);
  cv::Mat rvec, tvec;
  bool planar = true;
  for (const FloorPoint& p : points) planar = planar && std::abs(p.p_world.z() - points[0].p_world.z()) < 1e-9;
  // IPPE for coplanar points (the usual floor case), EPnP otherwise; then Levenberg-Marquardt.
  if (!cv::solvePnP(object, image, K, D, rvec, tvec, false, planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_EPNP))
    throw std::invalid_argument("solveExtrinsic: solvePnP failed (collinear points?)");
  cv::solvePnPRefineLM(object, image, K, D, rvec, tvec);
  std::vector<cv::Point2d> proj;
  cv::projectPoints(object, rvec, tvec, K, D, proj);
  ExtrinsicResult r;
  double s = 0;
  for (size_t i = 0; i < proj.size(); ++i) {
    const double e = cv::norm(proj[i] - image[i]);
    r.errors_px.push_back(e);
    s += e * e;
  }
  r.rms_px = std::sqrt(s / static_cast<double>(proj.size()));
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(tvec, te);
  r.T_camera_world.linear() = Re;
  r.T_camera_world.translation() = te;
  return r;
}

}  // namespace omniloc::vision
