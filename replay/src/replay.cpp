#include <omniloc/replay/replay.h>

#include <omniloc/data/error.h>
#include <omniloc/fusion/smoother.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/replay/report.h>

#include <cmath>
#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

namespace omniloc::replay {
namespace {

namespace fs = std::filesystem;

// Writes through `write(tmp)` then renames onto `path`: a reader never sees a partial file.
template <typename F>
void writeAtomically(const fs::path& path, F&& write, std::vector<fs::path>& written) {
  const fs::path tmp = path.string() + ".tmp";
  write(tmp);
  fs::rename(tmp, path);
  written.push_back(path);
}

data::Trajectory shifted(const data::Trajectory& t, double dt_s) {
  data::Trajectory out = t;
  for (double& s : out.t_s) s += dt_s;
  return out;
}

std::vector<fusion::TimeInterval> slipIntervals(const std::vector<odometry::SlipInterval>& slips) {
  std::vector<fusion::TimeInterval> out;
  for (const odometry::SlipInterval& s : slips) out.push_back({s.t_start_s, s.t_end_s});
  return out;
}

void note(ReplayResult& r, std::string text) {
  spdlog::info("{}", text);
  r.notes.push_back(std::move(text));
}

}  // namespace

ReplayResult runReplay(const ReplayOptions& opt) {
  ReplayResult r;
  r.dataset = data::loadDataset(opt.dataset, data::EncoderReadOptions{opt.lenient_time});
  const data::Dataset& d = r.dataset;
  if (opt.fuse_groundtruth && !d.groundtruth)
    throw data::InputError((d.folder / "groundtruth.tum").string(), 0, "", "missing: needed by --fuse-groundtruth");
  r.platform = d.platform;
  std::optional<data::Calibration> given;
  if (!opt.calib_file.empty()) {
    given = data::readCalibration(opt.calib_file);
    r.platform = data::applyCalibration(d.platform, *given, opt.calib_file.string());
    r.calibration = given;
    r.calibration_source = "calib.yaml " + opt.calib_file.string();
    note(r, fmt::format("applied calibration {}", opt.calib_file.string()));
  }
  fs::create_directories(opt.out);

  odometry::OdometryOptions o = opt.odometry;
  o.decode.report_only = !opt.robust;
  o.exclude_slipping_wheel = opt.robust;
  if (r.platform.wheelCount() != 4) {
    o.slip.enabled = false;
    note(r, fmt::format("slip detection needs 4 wheels; platform has {}: no slip.csv", r.platform.wheelCount()));
  }

  // Camera track on the camera clock; moved to the encoder clock once the offset is known.
  data::Trajectory camera_clock;
  if (d.video) {
    if (!d.camera) throw data::InputError((d.folder / "camera.yaml").string(), 0, "", "missing: needed to track the video");
    spdlog::info("tracking {} ...", d.video->string());
    r.track.emplace();
    camera_clock = vision::trackVideo(*d.video, *d.frames, d.folder / "frames.csv", *d.camera, d.folder / "camera.yaml",
                                      d.platform, 0.0, vision::TrackerOptions{}, &*r.track);
    note(r, fmt::format("tracked {} frames: {} poses ({} from three LEDs, {} from two)", r.track->frames,
                        camera_clock.size(), r.track->three_leds, r.track->two_leds));
  }

  // Calibration: full, offset only, or none.
  const bool have_offset = given && given->camera_time_offset_s;
  bool full = opt.calibrate == CalibrateMode::kAlways ||
              (opt.calibrate == CalibrateMode::kAuto && !given && d.video && !camera_clock.empty());
  if (opt.calibrate == CalibrateMode::kAuto && full)
    spdlog::info("no --calib given and the recording has a video: calibrating against the camera track "
                 "(--no-calibrate to skip)");
  bool offset_only = !full && d.video && !have_offset && !camera_clock.empty();
  if (full || offset_only) {
    fusion::CalibrationRecording rec;
    rec.name = d.folder.string();
    rec.encoders = &d.encoders;
    // Slip intervals of a first odometry pass are left out of the residuals.
    odometry::OdometryOptions first = o;
    first.covariance = false;
    rec.excluded = slipIntervals(odometry::robustOdometry(r.platform, d.encoders, first).slips);
    if (!camera_clock.empty()) {
      rec.reference = camera_clock;
      rec.estimate_time_offset = true;
      r.calibration_source = "camera";
    } else if (d.groundtruth) {
      rec.reference = *d.groundtruth;
      r.calibration_source = "groundtruth";
      note(r, "calibrated against groundtruth.tum (no video): metrics against it are not independent");
    } else {
      throw data::InputError(d.folder.string(), 0, "",
                             "--calibrate: no video with camera poses and no groundtruth.tum to calibrate against");
    }
    fusion::CalibrationOptions co = opt.calibration;
    if (offset_only) {
      co.estimate_radii = co.estimate_half_base = co.estimate_roller_angle = false;
      note(r, "the calibration has no camera_time_offset: estimating the offset alone (radii and half base held)");
    }
    fusion::CalibrationResult cr;
    try {
      cr = fusion::calibrate(r.platform, {rec}, co);
    } catch (const std::invalid_argument& e) {
      if (opt.calibrate == CalibrateMode::kAlways || offset_only) throw;
      // Automatic: a recording too short for radii and half base may still give the offset.
      note(r, fmt::format("automatic calibration not possible ({}): estimating the camera clock offset alone", e.what()));
      offset_only = true;
      co.estimate_radii = co.estimate_half_base = co.estimate_roller_angle = false;
      cr = fusion::calibrate(r.platform, {rec}, co);
      cr.calibration.wheel_radii_sigma_m.clear();
      cr.calibration.half_base_sigma_m.reset();
      cr.calibration.roller_angle_scale.reset();
      cr.calibration.roller_angle_scale_sigma.reset();
    }
    for (const std::string& w : cr.warnings) spdlog::warn("calibration: {}", w);
    data::Calibration c = cr.calibration;
    if (offset_only && given) {
      c = *given;
      c.camera_time_offset_s = cr.calibration.camera_time_offset_s;
      c.camera_time_offset_sigma_s = cr.calibration.camera_time_offset_sigma_s;
    } else if (!offset_only) {
      r.platform = data::applyCalibration(r.platform, c);
      if (given) {  // radii and half base re-estimated from the given ones; keep the given roller scale
        if (!c.roller_angle_scale) c.roller_angle_scale = given->roller_angle_scale;
      }
    }
    if (!rec.estimate_time_offset) c.camera_time_offset_s.reset(), c.camera_time_offset_sigma_s.reset();
    r.calibration = c;
    r.calibration_run = std::move(cr);
    note(r, fmt::format("calibrated ({}) against the {} poses{}", offset_only ? "camera clock offset" : "radii, half base, offset",
                        r.calibration_source,
                        c.camera_time_offset_s ? fmt::format(": camera_time_offset {:.6f} s", *c.camera_time_offset_s) : ""));
  } else if (!r.calibration) {
    r.calibration_source = "nominal";
    note(r, "no calibration: nominal platform.yaml parameters");
  }
  const bool radii_calibrated = given || (full && !offset_only);
  if (r.calibration && r.calibration->camera_time_offset_s) r.time_offset_s = *r.calibration->camera_time_offset_s;
  if (r.calibration)
    writeAtomically(opt.out / "calib.yaml", [&](const fs::path& p) { data::writeCalibration(*r.calibration, p); },
                    r.written);

  if (d.video) {
    r.camera = shifted(camera_clock, r.time_offset_s);
    writeAtomically(opt.out / "camera.tum", [&](const fs::path& p) { data::writeTum(*r.camera, p); }, r.written);
  }

  // Odometry.
  r.odometry = odometry::robustOdometry(r.platform, d.encoders, o);
  data::Trajectory& odo = r.odometry_world;
  odo = r.odometry.trajectory;
  if (opt.initial_pose) {
    odo = odometry::anchorAt(odo, odo.t_s.front(), *opt.initial_pose);
  } else if (r.camera && !r.camera->empty() && r.camera->t_s.front() >= odo.t_s.front() &&
             r.camera->t_s.front() <= odo.t_s.back()) {
    odo = odometry::anchorAt(odo, r.camera->t_s.front(), r.camera->T_world_body.front());
    note(r, fmt::format("odometry starts at the first camera pose (t = {:.3f} s)", r.camera->t_s.front()));
  } else if (d.groundtruth) {
    odo = odometry::anchorAt(odo, d.groundtruth->t_s.front(), d.groundtruth->T_world_body.front());
    note(r, fmt::format("odometry starts at the first ground-truth pose (t = {:.3f} s)", d.groundtruth->t_s.front()));
  }
  std::vector<Eigen::Matrix3d> cov = r.odometry.covariance;
  odometry::rotateCovariance(cov, odo.T_world_body.front().phi - r.odometry.trajectory.T_world_body.front().phi);
  writeAtomically(opt.out / "odometry.tum", [&](const fs::path& p) { data::writeTum(odo, p); }, r.written);
  writeAtomically(opt.out / "odometry_cov.csv", [&](const fs::path& p) { odometry::writeCovarianceCsv(odo, cov, p); },
                  r.written);
  writeAtomically(opt.out / "glitches.csv",
                  [&](const fs::path& p) { odometry::writeGlitchesCsv(r.odometry.decoded.glitches, p); }, r.written);
  for (const odometry::Glitch& g : r.odometry.decoded.glitches)
    spdlog::warn("encoders.csv sample {} (line {}): {} wheel {}: {}", g.sample, g.sample + 2, odometry::toString(g.kind),
                 g.wheel + 1, g.detail);
  if (o.slip.enabled) {
    writeAtomically(opt.out / "slip.csv", [&](const fs::path& p) { odometry::writeSlipCsv(r.odometry.slips, p); },
                    r.written);
    note(r, fmt::format("{} slip intervals{}", r.odometry.slips.size(),
                        opt.robust ? ", slipping wheels excluded" : ", reported only (no --robust)"));
  }
  if (r.odometry.held_samples)
    spdlog::warn("{} samples without enough wheels for a fit: previous twist held", r.odometry.held_samples);

  // Fusion.
  const data::Trajectory* fuse_with = opt.fuse_groundtruth ? &*d.groundtruth : r.camera ? &*r.camera : nullptr;
  if (opt.fuse_groundtruth) spdlog::warn("--fuse-groundtruth: fusing ground truth as if it were the camera (testing only)");
  if (fuse_with && !fuse_with->empty()) {
    const double sxy = opt.camera_sigma_xy_m, sphi = opt.camera_sigma_phi_rad;
    const Eigen::Matrix3d R = Eigen::Vector3d(sxy * sxy, sxy * sxy, sphi * sphi).asDiagonal();
    // Uncalibrated radii: the radius tolerance; calibrated: the increments' default.
    fusion::IncrementOptions io;
    if (!radii_calibrated) io.radius_sigma = o.slip.radius_tolerance;
    const fusion::SmootherResult f = fusion::smoothTrajectory(fusion::odometryIncrements(r.platform, r.odometry, io),
                                                              r.odometry.trajectory.t_s.front(), *fuse_with, {R});
    r.fused = f.fused;
    writeAtomically(opt.out / "fused.tum", [&](const fs::path& p) { data::writeTum(*r.fused, p); }, r.written);
    note(r, fmt::format("fused {} poses ({} frames used, {} rejected by the gate, {} resets, {} outside the encoder span)",
                        f.fused.size(), f.camera_used, f.camera_rejected, f.resets, f.camera_outside));
  }

  // Metrics from the files as written (so they equal `omniloc evaluate` on them).
  if (d.groundtruth) {
    for (const char* name : {"camera", "odometry", "fused"}) {
      const fs::path file = opt.out / (std::string(name) + ".tum");
      if (!fs::exists(file)) continue;
      const data::Trajectory est = data::readTum(file);
      for (data::Alignment a : {data::Alignment::kNone, data::Alignment::kSE2}) {
        data::EvaluateOptions eo = r.metric_options;
        eo.alignment = a;
        try {
          r.metrics[name][data::toString(a)] = data::evaluate(*d.groundtruth, est, eo);
        } catch (const std::invalid_argument& e) {
          note(r, fmt::format("{}: not scored against groundtruth.tum: {}", name, e.what()));
        }
      }
    }
    writeAtomically(opt.out / "metrics.json", [&](const fs::path& p) { writeMetricsJson(r, p); }, r.written);
  }
  if (opt.report)
    writeAtomically(opt.out / "report.html", [&](const fs::path& p) { writeReport(r, p); }, r.written);
  return r;
}

void writeMetricsJson(const ReplayResult& r, const std::filesystem::path& path) {
  nlohmann::json j;
  j["reference"] = (r.dataset.folder / "groundtruth.tum").string();
  j["clock"] = "encoder";
  j["camera_time_offset_s"] = r.time_offset_s;
  nlohmann::json& t = j["trajectories"];
  t = nlohmann::json::object();
  for (const auto& [name, by_alignment] : r.metrics)
    for (const auto& [alignment, result] : by_alignment) t[name][alignment] = nlohmann::json::parse(data::toJsonString(result));
  std::ofstream out(path);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write file", path.string()));
  out << j.dump(2) << "\n";
}

}  // namespace omniloc::replay
