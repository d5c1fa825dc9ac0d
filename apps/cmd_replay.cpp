#include <omniloc/data/calibration.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/error.h>
#include <omniloc/fusion/smoother.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/odometry.h>

#include <cmath>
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

// OUT/fused.tum: RTS smoothing of the odometry increments and `poses` (encoder clock).
void writeFused(const data::Platform& platform, const odometry::OdometryResult& r, const data::Trajectory& poses,
                double sigma_xy_m, double sigma_phi_rad, double radius_sigma, const std::filesystem::path& path) {
  const Eigen::Matrix3d R =
      Eigen::Vector3d(sigma_xy_m * sigma_xy_m, sigma_xy_m * sigma_xy_m, sigma_phi_rad * sigma_phi_rad).asDiagonal();
  const fusion::SmootherResult f =
      fusion::smoothTrajectory(fusion::odometryIncrements(platform, r, {.radius_sigma = radius_sigma}),
                               r.trajectory.t_s.front(), poses, {R});
  data::writeTum(f.fused, path);
  fmt::print("wrote {} ({} poses; {} frames used, {} rejected by the gate, {} resets, {} outside the encoder span)\n",
             path.string(), f.fused.size(), f.camera_used, f.camera_rejected, f.resets, f.camera_outside);
}

}  // namespace

Command addReplayCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "replay",
      "Process a recorded dataset folder: dead-reckon the wheel encoders and write\n"
      "OUT/odometry.tum (one pose per encoder sample, encoder clock). The odometry starts at\n"
      "--initial-pose if given, else at the first ground-truth pose (groundtruth.tum), else at\n"
      "the origin. --calib applies calibrated wheel radii and half base.\n"
      "Also written (4-wheel platforms):\n"
      "  OUT/slip.csv t_start,t_end,wheel,peak,confidence: intervals where the redundant wheel\n"
      "    residual e = dtheta - J J^+ dtheta fails a chi-square test over --slip-window (noise:\n"
      "    encoder quantisation q^2/6 plus --radius-tolerance; threshold set by\n"
      "    --false-alarms-per-hour). wheel (1-based) is the wheel whose exclusion leaves the\n"
      "    smoothest body twist around the interval; peak is the largest |e| [rad]; confidence\n"
      "    is the probability of that wheel among all (profile likelihood R_i^(-m/2) of the\n"
      "    leave-one-out roughness R_i, uniform prior): 1 = clear, 0.25 = cannot tell.\n"
      "  OUT/odometry_cov.csv t,xx,xy,xphi,yy,yphi,phiphi: first-order pose covariance\n"
      "    [m^2, m rad, rad^2] from quantisation and radius tolerance, relative to the first pose.\n"
      "  OUT/glitches.csv sample,last_sample,kind,wheel,detail: decoding glitches (time going\n"
      "    back or repeating: sample dropped; jump above --max-wheel-rate; counter stuck while\n"
      "    the others move by more than --stuck-counts).\n"
      "Without --robust, odometry.tum is plain least squares and glitches and slips are only\n"
      "reported; with --robust, jumps and stuck runs are excluded and inside slip intervals the\n"
      "twist is re-fitted from the other three wheels, with the covariance inflated.\n"
      "With a video, also tracks the LEDs into OUT/camera.tum (as 'omniloc track'), on the\n"
      "encoder clock when --calib has camera_time_offset, else on the camera clock.\n"
      "  OUT/fused.tum (with a video): odometry and camera track smoothed at the encoder rate\n"
      "    (fusion/smoother.h).\n"
      "Example: omniloc replay runs/run-01 --out out/run-01 --robust");
  auto dataset = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto calib = std::make_shared<std::string>();
  auto initial = std::make_shared<std::string>();
  cmd->add_option("DATASET", *dataset, "Dataset folder (docs/dataset.md)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--out", *out, "Output folder (created if needed)")->required();
  cmd->add_option("--calib", *calib, "calib.yaml with wheel_radii and half_base")->check(CLI::ExistingFile);
  cmd->add_option("--initial-pose", *initial, "Start pose x,y,phi [m, m, rad] at the first encoder sample");
  auto opt = std::make_shared<odometry::OdometryOptions>();
  auto robust = std::make_shared<bool>(false);
  auto lenient = std::make_shared<bool>(false);
  auto fuse_gt = std::make_shared<bool>(false);
  // Default: about the tracker's measured error on the simulator's 3 m ceiling camera (0.36 mm ATE).
  auto cam_sigma = std::make_shared<std::pair<double, double>>(0.0003, 0.0003);
  cmd->add_flag("--robust", *robust, "Apply the glitch rules and exclude slipping wheels (see above)");
  cmd->add_flag("--lenient-time", *lenient,
                "Accept encoders.csv rows whose t does not increase (reported in glitches.csv, dropped)");
  cmd->add_option("--radius-tolerance", opt->slip.radius_tolerance, "1-sigma relative wheel radius uncertainty")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--slip-window", opt->slip.window_s, "Chi-square test window [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--false-alarms-per-hour", opt->slip.false_alarms_per_hour,
                  "Slip-free false alarm rate that sets the test threshold")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--max-wheel-rate", opt->decode.max_wheel_rate_rad_s, "Faster wheel increments are jumps [rad/s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--stuck-counts", opt->decode.stuck_min_counts,
                  "A counter unchanged while the others turn it by more counts is stuck")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--fuse-groundtruth", *fuse_gt,
                "Testing only: write OUT/fused.tum fusing groundtruth.tum instead of the camera track");
  cmd->add_option("--camera-sigma", *cam_sigma, "Camera pose noise for fused.tum: xy [m] phi [rad]")
      ->capture_default_str();
  return {cmd, [=]() {
    const data::Dataset d = data::loadDataset(*dataset, data::EncoderReadOptions{*lenient});
    data::Platform platform = d.platform;
    if (!calib->empty()) {
      platform = data::applyCalibration(platform, data::readCalibration(*calib), *calib);
      spdlog::info("applied calibration {}", *calib);
    }
    std::optional<data::Trajectory> camera;  // on the encoder clock
    if (d.video) {
      std::filesystem::create_directories(*out);
      camera = writeCameraTrack(d, *calib, *out);  // OUT/camera.tum (cmd_track.cpp)
    }
    if (*fuse_gt && !d.groundtruth)
      throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing: needed by --fuse-groundtruth");
    odometry::OdometryOptions o = *opt;
    o.decode.report_only = !*robust;
    o.exclude_slipping_wheel = *robust;
    if (platform.wheelCount() != 4) {
      o.slip.enabled = false;
      spdlog::warn("slip detection needs 4 wheels; platform has {}: no slip.csv", platform.wheelCount());
    }
    odometry::OdometryResult r;  // fused single pass: the same result as robustOdometry (test_fused_pass.cpp)
    odometry::fusedOdometry(platform, d.encoders, o, r);
    data::Trajectory odo = r.trajectory;
    if (!initial->empty()) {
      odo = odometry::anchorAt(odo, odo.t_s.front(), parsePose(*initial));
    } else if (camera && !camera->empty() && camera->t_s.front() >= odo.t_s.front() &&
               camera->t_s.front() <= odo.t_s.back()) {
      odo = odometry::anchorAt(odo, camera->t_s.front(), camera->T_world_body.front());
      spdlog::info("odometry starts at the first camera pose (t = {:.3f} s)", camera->t_s.front());
    } else if (d.groundtruth) {
      odo = odometry::anchorAt(odo, d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
      spdlog::info("odometry starts at the first ground-truth pose (t = {:.3f} s)", d.groundtruth->t_s.front());
    }
    odometry::rotateCovariance(r.covariance, odo.T_world_body.front().phi - r.trajectory.T_world_body.front().phi);
    std::filesystem::create_directories(*out);
    const std::filesystem::path dir(*out);
    data::writeTum(odo, dir / "odometry.tum");
    fmt::print("wrote {} ({} poses, {:.1f} s)\n", (dir / "odometry.tum").string(), odo.size(), odo.t_s.back() - odo.t_s.front());
    odometry::writeCovarianceCsv(odo, r.covariance, dir / "odometry_cov.csv");
    odometry::writeGlitchesCsv(r.decoded.glitches, dir / "glitches.csv");
    for (const odometry::Glitch& g : r.decoded.glitches)
      spdlog::warn("encoders.csv sample {} (line {}): {} wheel {}: {}", g.sample, g.sample + 2,
                   odometry::toString(g.kind), g.wheel + 1, g.detail);
    if (o.slip.enabled) {
      odometry::writeSlipCsv(r.slips, dir / "slip.csv");
      fmt::print("wrote {} ({} slip intervals{})\n", (dir / "slip.csv").string(), r.slips.size(),
                 *robust ? ", slipping wheels excluded" : ", reported only (no --robust)");
    }
    // Uncalibrated radii: the --radius-tolerance; calibrated: the increments' default (5e-4).
    const double radius_sigma = calib->empty() ? o.slip.radius_tolerance : fusion::IncrementOptions{}.radius_sigma;
    if (*fuse_gt) {
      spdlog::warn("--fuse-groundtruth: fusing ground truth as if it were the camera (testing only)");
      writeFused(platform, r, *d.groundtruth, cam_sigma->first, cam_sigma->second, radius_sigma, dir / "fused.tum");
    } else if (d.video) {
      if (calib->empty()) spdlog::warn("fused.tum: no --calib camera_time_offset, camera clock taken as encoder clock");
      writeFused(platform, r, data::readTum(dir / "camera.tum"), cam_sigma->first, cam_sigma->second,
                 radius_sigma, dir / "fused.tum");
    }
    if (r.held_samples) spdlog::warn("{} samples without enough wheels for a fit: previous twist held", r.held_samples);
    const Eigen::Matrix3d& P = r.covariance.back();
    fmt::print("final pose sigma: x {:.4f} m, y {:.4f} m, phi {:.3f} deg; {} glitches\n", std::sqrt(P(0, 0)),
               std::sqrt(P(1, 1)), std::sqrt(P(2, 2)) * 180.0 / M_PI, r.decoded.glitches.size());
    return 0;
  }};
}

}  // namespace omniloc::apps
