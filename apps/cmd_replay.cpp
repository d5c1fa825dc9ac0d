#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/odometry/integrator.h>

#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {
namespace {

mrpt::math::TPose2D parsePose(const std::string& text) {
  double v[3];
  size_t pos = 0;
  for (int i = 0; i < 3; ++i) {
    const size_t comma = text.find(',', pos);
    const std::string part = text.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    size_t used = 0;
    try {
      v[i] = std::stod(part, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != part.size() || !std::isfinite(v[i]) || (i < 2) != (comma != std::string::npos))
      throw std::invalid_argument(fmt::format("--initial-pose: expected x,y,phi (m, m, rad), got \"{}\"", text));
    pos = comma + 1;
  }
  return mrpt::math::TPose2D(v[0], v[1], v[2]);
}

}  // namespace

Command addReplayCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Process a recorded dataset folder: dead-reckon the wheel encoders and write\n"
      "OUT/odometry.tum (one pose per encoder sample, encoder clock). The odometry starts at\n"
      "--initial-pose if given, else at the first ground-truth pose (groundtruth.tum), else at\n"
      "the origin. --calib applies calibrated wheel radii and half base.\n"
      "With a video, also tracks the LEDs into OUT/camera.tum (as 'omniloc track'), on the\n"
      "encoder clock when --calib has camera_time_offset, else on the camera clock.\n"
      "Example: omniloc replay runs/run-01 --out out/run-01");
  auto dataset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto calib = std::make_shared<std::string>();
  auto initial = std::make_shared<std::string>();
  cmd->add_option("DATASET", *dataset, "Dataset folder (docs/dataset.md)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output folder (created if needed)")->required();
  cmd->add_option("--calib", *calib, "calib.yaml with wheel_radii and half_base")->check(CLI::ExistingFile);
  cmd->add_option("--initial-pose", *initial, "Start pose x,y,phi [m, m, rad] at the first encoder sample");
  return {cmd, [=]() {
    const data::Dataset d = data::loadDataset(*dataset);
    data::Platform platform = d.platform;
    if (!calib->empty()) {
      platform = data::applyCalibration(platform, data::readCalibration(*calib), *calib);
      spdlog::info("applied calibration {}", *calib);
    }
    if (d.video) writeCameraTrack(d, *calib, *out);  // OUT/camera.tum (cmd_track.cpp)
    data::Trajectory odo = odometry::deadReckon(platform, d.encoders);
    if (!initial->empty()) {
      odo = odometry::anchorAt(odo, odo.t_s.front(), parsePose(*initial));
    } else if (d.groundtruth) {
      odo = odometry::anchorAt(odo, d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
      spdlog::info("odometry starts at the first ground-truth pose (t = {:.3f} s)", d.groundtruth->t_s.front());
    }
    std::filesystem::create_directories(*out);
    const std::filesystem::path path = std::filesystem::path(*out) / "odometry.tum";
    data::writeTum(odo, path);
    fmt::print("wrote {} ({} poses, {:.1f} s)\n", path.string(), odo.size(), odo.t_s.back() - odo.t_s.front());
    return 0;
  }};
}

}  // namespace omniloc::apps
