#include <omniloc/data/camera.h>
#include <omniloc/data/error.h>
#include <omniloc/vision/camera_calib.h>

#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {

Command addCameraCalibCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "camera-calib",
      "Calibrate the ceiling camera and write camera.yaml (docs/dataset.md).\n"
      "Intrinsics: --images of a chessboard (--board inner corners COLSxROWS, --square side [m]),\n"
      "OpenCV calibrateCamera with k1 k2 p1 p2 (k3 too with --fit-k3), or reuse --intrinsics FILE.\n"
      "Extrinsic T_camera_world: --floor-points CSV (x,y,z,u,v: >= 4 known floor points and their\n"
      "pixels), solvePnP. Prints the reprojection errors of both. Without --floor-points the\n"
      "extrinsic of --intrinsics is kept, or identity is written (with a warning).\n"
      "Example: omniloc camera-calib --images calib/*.png --board 9x6 --square 0.04 \\\n"
      "           --floor-points floor.csv --out run-01/camera.yaml");
  auto images = std::make_shared<std::vector<std::string>>();
  auto board = std::make_shared<std::string>("9x6");
  auto square = std::make_shared<double>(0.04);
  auto intrinsics = std::make_shared<std::string>();
  auto floor = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto fit_k3 = std::make_shared<bool>(false);
  cmd->add_option("--images", *images, "Chessboard images")->check(CLI::ExistingFile);
  cmd->add_option("--board", *board, "Inner corners COLSxROWS")->capture_default_str();
  cmd->add_option("--square", *square, "Square side [m]")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--fit-k3", *fit_k3, "Also estimate k3 (default: fixed at 0)");
  cmd->add_option("--intrinsics", *intrinsics, "camera.yaml whose intrinsics to use instead of --images")
      ->check(CLI::ExistingFile);
  cmd->add_option("--floor-points", *floor, "CSV x,y,z,u,v of known floor points")->check(CLI::ExistingFile);
  cmd->add_option("--out", *out, "camera.yaml to write")->required();
  return {cmd, [=]() {
    if (images->empty() == intrinsics->empty())
      throw std::invalid_argument("camera-calib: give either --images or --intrinsics");
    data::CameraModel camera;
    if (!images->empty()) {
      vision::ChessboardSpec spec;
      spec.square_m = *square;
      char x = 0;
      if (std::sscanf(board->c_str(), "%d%c%d", &spec.inner_cols, &x, &spec.inner_rows) != 3 || x != 'x' ||
          spec.inner_cols < 2 || spec.inner_rows < 2)
        throw std::invalid_argument(fmt::format("--board: expected COLSxROWS inner corners, got \"{}\"", *board));
      std::vector<cv::Mat> mats;
      for (const std::string& f : *images) {
        cv::Mat m = cv::imread(f, cv::IMREAD_GRAYSCALE);
        if (m.empty()) throw data::InputError(f, 0, "", "not a readable image");
        mats.push_back(m);
      }
      const vision::IntrinsicsResult r = vision::calibrateIntrinsics(mats, *images, spec, !*fit_k3);
      for (size_t i = 0; i < r.used.size(); ++i)
        fmt::print("{}: reprojection rms {:.4f} px\n", r.used[i], r.per_image_rms_px[i]);
      for (const std::string& f : r.rejected) spdlog::warn("{}: no {} chessboard found; not used", f, *board);
      fmt::print("intrinsics from {} of {} images: reprojection rms {:.4f} px\n", r.used.size(), images->size(), r.rms_px);
      camera = r.camera;
    } else {
      camera = data::readCamera(*intrinsics);
    }
    const Eigen::Matrix3d& K = camera.camera_matrix;
    fmt::print("fx {:.3f} fy {:.3f} cx {:.3f} cy {:.3f}; k1 {:.6f} k2 {:.6f} p1 {:.6f} p2 {:.6f} k3 {:.6f}\n", K(0, 0),
               K(1, 1), K(0, 2), K(1, 2), camera.distortion[0], camera.distortion[1], camera.distortion[2],
               camera.distortion[3], camera.distortion[4]);
    if (!floor->empty()) {
      const std::vector<vision::FloorPoint> points = vision::readFloorPoints(*floor);
      const vision::ExtrinsicResult e = vision::solveExtrinsic(camera, points);
      for (size_t i = 0; i < points.size(); ++i)
        fmt::print("floor point {} ({:.3f}, {:.3f}, {:.3f}): reprojection error {:.4f} px\n", i + 1,
                   points[i].p_world.x(), points[i].p_world.y(), points[i].p_world.z(), e.errors_px[i]);
      fmt::print("extrinsic from {} floor points: reprojection rms {:.4f} px\n", points.size(), e.rms_px);
      camera.T_camera_world = e.T_camera_world;
      const Eigen::Vector3d c = e.T_camera_world.inverse().translation();
      fmt::print("camera centre in the world: ({:.4f}, {:.4f}, {:.4f}) m\n", c.x(), c.y(), c.z());
    } else if (images->empty()) {
      fmt::print("extrinsic kept from {}\n", *intrinsics);
    } else {
      camera.T_camera_world = Eigen::Isometry3d::Identity();
      spdlog::warn("no --floor-points: T_camera_world written as identity (not calibrated)");
    }
    const std::filesystem::path path(*out);
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    data::writeCamera(camera, path);
    fmt::print("wrote {}\n", path.string());
    return 0;
  }};
}

}  // namespace omniloc::apps
