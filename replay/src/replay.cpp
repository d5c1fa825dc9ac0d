#include <omniloc/replay/replay.h>

#include <omniloc/data/error.h>
#include <omniloc/fusion/calibration_policy.h>
#include <omniloc/fusion/smoother.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/replay/rawlog.h>
#include <omniloc/replay/report.h>
#include <omniloc/vision/video_reader.h>
#include <omniloc/vision/pose_tracker.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <future>

#include <fmt/format.h>
#include <fmt/os.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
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

void cutEncoders(data::EncoderLog& log, double t_end_s) {
  const size_t n = static_cast<size_t>(std::upper_bound(log.t_encoder_s.begin(), log.t_encoder_s.end(), t_end_s) -
                                       log.t_encoder_s.begin());
  log.t_encoder_s.resize(std::min(log.t_encoder_s.size(), std::max<size_t>(n, 2)));
  log.ticks.resize(log.t_encoder_s.size() * static_cast<size_t>(log.wheel_count));
}

void cutTrajectory(data::Trajectory& t, double t_end_s) {
  const size_t n = static_cast<size_t>(std::upper_bound(t.t_s.begin(), t.t_s.end(), t_end_s) - t.t_s.begin());
  t.t_s.resize(std::min(t.t_s.size(), std::max<size_t>(n, 2)));
  t.T_world_body.resize(t.t_s.size());
}

void note(ReplayResult& r, std::string text) {
  spdlog::info("{}", text);
  r.notes.push_back(std::move(text));
}

// A failure (replay.h): logged as an error, or as a warning with --allow-fallback.
void fail(ReplayResult& r, bool allowed, std::string text) {
  if (allowed) spdlog::warn("{} (--allow-fallback: continuing)", text);
  else spdlog::error("{}", text);
  r.failures.push_back(std::move(text));
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// "\r[=====     ]  45 %  640/1426 frames  130 fps  6 s left" on stderr, at most 5 times a second.
class ProgressBar {
 public:
  ProgressBar(bool enabled, size_t total) : enabled_(enabled), total_(total), start_(clock::now()) {}
  void update(size_t done) {
    if (!enabled_) return;
    const auto now = clock::now();
    if (done < total_ && now - last_ < std::chrono::milliseconds(200)) return;
    last_ = now;
    const double el = std::chrono::duration<double>(now - start_).count();
    const double rate = el > 0 ? static_cast<double>(done) / el : 0.0;
    const double f = total_ ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
    const int w = 30, fill = static_cast<int>(f * w);
    std::fprintf(stderr, "\r[%s%s] %3.0f %%  %zu/%zu frames  %.0f fps  %s   ", std::string(static_cast<size_t>(fill), '=').c_str(),
                 std::string(static_cast<size_t>(w - fill), ' ').c_str(), 100 * f, done, total_, rate,
                 rate > 0 ? fmt::format("{:.0f} s left", static_cast<double>(total_ - done) / rate).c_str() : "");
    std::fflush(stderr);
  }
  void finish() {
    if (enabled_) std::fprintf(stderr, "\n");
  }

 private:
  using clock = std::chrono::steady_clock;
  bool enabled_;
  size_t total_;
  clock::time_point start_, last_;
};

vision::TrackVideoOptions videoOptions(const ReplayOptions& opt) {
  vision::TrackVideoOptions v;
  v.tracker = opt.tracker;
  v.reader.decoders = opt.decoders;
  v.reader.mjpg_luma = opt.mjpg_luma;
  return v;
}

}  // namespace

data::Trajectory trackVideoPipelined(const data::Dataset& d, vision::TrackSummary& s, const std::atomic<bool>* stop,
                                     bool progress, const std::filesystem::path* save_frames_dir,
                                     std::pair<size_t, cv::Mat>* report_frame, vision::TrackVideoOptions to) {
  if (!d.video || !d.frames || !d.camera) throw std::invalid_argument("trackVideoPipelined: dataset without video");
  vision::requireMarker(d.platform, (d.folder / "platform.yaml").string());
  to.stop = stop;
  ProgressBar bar(progress, d.frames->size());
  to.on_frame = [&](size_t k, const cv::Mat& frame, const vision::TrackResult& r) {
    if (save_frames_dir &&
        !cv::imwrite((*save_frames_dir / fmt::format("frame_{:06d}.png", d.frames->frame[k])).string(), frame))
      throw std::runtime_error(fmt::format("{}: cannot write frame {}", save_frames_dir->string(), d.frames->frame[k]));
    if (report_frame && report_frame->second.empty() && 2 * k >= d.frames->size() &&
        (r.status == vision::TrackStatus::kThreeLeds || r.status == vision::TrackStatus::kAprilTag))
      *report_frame = {k, frame};
    bar.update(k + 1);
  };
  data::Trajectory out = vision::trackVideo(*d.video, *d.frames, d.folder / "frames.csv", *d.camera,
                                            d.folder / "camera.yaml", d.platform, to, &s);
  bar.finish();
  return out;
}

ReplayResult runReplay(const ReplayOptions& opt) {
  const auto t_start = std::chrono::steady_clock::now();
  ReplayResult r;
  r.dataset = data::loadDataset(opt.dataset, data::EncoderReadOptions{opt.lenient_time});
  r.times.load_s = secondsSince(t_start);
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

  // The calibration leaves out the slip intervals of a first odometry pass, as detected (no
  // margin; calibration_policy.h: SlipHandling::kExclude, the offset alone as the fallback): it
  // needs the encoders only, so it runs beside the video (again after it if the recording is cut there).
  const bool have_offset = given && given->camera_time_offset_s;
  odometry::OdometryOptions first_pass = o;
  first_pass.covariance = false;
  const auto slipPass = [&] {
    return fusion::slipExclusions(odometry::robustOdometry(r.platform, d.encoders, first_pass).slips, 0.0);
  };
  std::future<std::vector<fusion::TimeInterval>> slip_pass;
  if (d.video && (opt.calibrate == CalibrateMode::kAlways || !given || !have_offset))
    slip_pass = std::async(std::launch::async, slipPass);

  // Camera track on the camera clock; moved to the encoder clock once the offset is known.
  data::Trajectory camera_clock;
  if (d.video) {
    if (!d.camera) throw data::InputError((d.folder / "camera.yaml").string(), 0, "", "missing: needed to track the video");
    spdlog::info("tracking {} ...", d.video->string());
    r.track.emplace();
    const fs::path images = opt.out / "replay_Images";
    if (opt.rawlog) fs::create_directories(images);
    const auto t_video = std::chrono::steady_clock::now();
    camera_clock = trackVideoPipelined(d, *r.track, opt.stop, opt.progress, opt.rawlog ? &images : nullptr,
                                       &r.report_frame, videoOptions(opt));
    r.decoding = r.track->decoding;
    r.times.video_s = secondsSince(t_video);
    note(r, "video decoding: " + r.decoding);
    r.times.decode_s = r.track->decode_s;
    r.times.track_s = r.track->track_s;
    if (r.track->frames < d.frames->size()) {
      // Interrupted or a truncated video: cut the recording at the last tracked frame (camera clock + the known
      // offset).
      r.interrupted = !r.track->truncated;
      if (slip_pass.valid()) slip_pass.wait(), slip_pass = {};  // on the whole recording: redone below
      // Unknown offset: keep the encoders up to the offset search range beyond, for the calibration.
      const double t_cut = (r.track->frames ? d.frames->t_camera_s[r.track->frames - 1] : d.frames->t_camera_s.front()) +
                           (given && given->camera_time_offset_s ? *given->camera_time_offset_s
                                                                 : opt.calibration.max_time_offset_s);
      cutEncoders(r.dataset.encoders, t_cut);
      if (r.dataset.groundtruth) cutTrajectory(*r.dataset.groundtruth, t_cut);
      r.interrupted_at_s = t_cut;
      note(r, fmt::format("{}: {} of {} frames processed; encoders and ground truth cut at t = {:.3f} s (encoder "
                          "clock); every output covers that part only",
                          r.track->truncated ? "TRUNCATED VIDEO" : "INTERRUPTED while tracking", r.track->frames,
                          d.frames->size(), t_cut));
    }
    note(r, vision::describe(*r.track));
    if (camera_clock.empty() && r.track->frames > 0)
      fail(r, opt.allow_fallback,
           fmt::format("{}: no pose from any of {} frames (LEDs not found; check camera.yaml, the LED geometry in "
                       "platform.yaml and the exposure): no camera.tum poses, no calibration against the camera, "
                       "no fused.tum",
                       d.video->string(), r.track->frames));
  }
  auto t_stage = std::chrono::steady_clock::now();

  // Calibration: full, offset only, or none.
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
    rec.excluded = slip_pass.valid() ? slip_pass.get() : slipPass();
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
      co = fusion::offsetOnly(co);
      note(r, "the calibration has no camera_time_offset: estimating the offset alone (radii and half base held)");
    }
    fusion::CalibrationResult cr;
    try {
      cr = fusion::calibrateWithSlipPolicy(r.platform, {rec}, co, fusion::SlipHandling::kExclude).result;
    } catch (const std::invalid_argument& e) {
      if (opt.calibrate == CalibrateMode::kAlways || offset_only) throw;
      // Automatic: a recording too short for radii and half base may still give the offset.
      note(r, fmt::format("automatic calibration not possible ({}): estimating the camera clock offset alone", e.what()));
      offset_only = true;
      co = fusion::offsetOnly(co);
      try {
        cr = fusion::calibrateWithSlipPolicy(r.platform, {rec}, co, fusion::SlipHandling::kExclude).result;
      } catch (const std::invalid_argument& e2) {
        fail(r, opt.allow_fallback,
             fmt::format("neither the calibration nor the camera clock offset alone can be estimated ({}): {} "
                         "parameters, and camera.tum and fused.tum take the camera clock as the encoder clock "
                         "(offset 0)",
                         e2.what(), given ? "the --calib" : "nominal platform.yaml"));
        offset_only = false;
        full = false;
        r.calibration_source = given ? "calib.yaml " + opt.calib_file.string() : "nominal";
      }
      cr.calibration.wheel_radii_sigma_m.clear();
      cr.calibration.half_base_sigma_m.reset();
      cr.calibration.roller_angle_scale.reset();
      cr.calibration.roller_angle_scale_sigma.reset();
    }
    for (const std::string& w : cr.warnings) spdlog::warn("calibration: {}", w);
    if (full || offset_only) {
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
    }
  } else if (!r.calibration) {
    r.calibration_source = "nominal";
    note(r, "no calibration: nominal platform.yaml parameters");
  }
  r.times.calibrate_s = secondsSince(t_stage);
  t_stage = std::chrono::steady_clock::now();
  const bool radii_calibrated = given || (full && !offset_only);
  if (r.calibration && r.calibration->camera_time_offset_s) r.time_offset_s = *r.calibration->camera_time_offset_s;
  if (r.calibration)
    writeAtomically(opt.out / "calib.yaml", [&](const fs::path& p) { data::writeCalibration(*r.calibration, p); },
                    r.written);

  if (d.video) {
    r.camera = shifted(camera_clock, r.time_offset_s);
    writeAtomically(opt.out / "camera.tum", [&](const fs::path& p) { data::writeTum(*r.camera, p); }, r.written);
  }

  // Odometry; with a video the slipping wheels are named from the camera twist.
  if (o.slip.enabled) {
    const bool use_camera = opt.camera_slip_wheels && r.camera && r.camera->size() >= 2;
    CameraSlipOptions co{opt.camera_sigma_xy_m, opt.camera_sigma_phi_rad, o.slip.radius_tolerance};
    // Calibrated radii: three times the calibration's largest relative radius sigma (at least 1e-3).
    if (r.calibration && r.calibration->wheel_radii_sigma_m.size() == r.calibration->wheel_radii_m.size()) {
      double rel = 0;
      for (size_t i = 0; i < r.calibration->wheel_radii_m.size(); ++i)
        rel = std::max(rel, r.calibration->wheel_radii_sigma_m[i] / r.calibration->wheel_radii_m[i]);
      if (rel > 0) co.radius_sigma = std::max(3 * rel, 1e-3);
    }
    o.identify_slip_wheels = [&r, use_camera, co](const odometry::DecodedEncoders& dec,
                                                  std::vector<odometry::SlipInterval>& slips) {
      r.history_slips = slips;
      if (use_camera) r.camera_slip = identifySlipWheels(dec, r.platform, *r.camera, co, slips);
    };
  }
  odometry::fusedOdometry(r.platform, d.encoders, o, r.odometry);  // robustOdometry's result, one pass
  if (r.camera_slip)
    note(r, fmt::format("slipping wheels named from the camera twist on {} of {} intervals ({} differ from the encoder "
                        "history alone; {} without camera poses at both ends)",
                        r.camera_slip->identified, r.odometry.slips.size(), r.camera_slip->changed,
                        r.camera_slip->without_camera));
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
    note(r, "slip test noise model: " + odometry::describe(r.odometry.slip_noise));
  }
  if (r.odometry.held_samples)
    spdlog::warn("{} samples without enough wheels for a fit: previous twist held", r.odometry.held_samples);

  r.times.odometry_s = secondsSince(t_stage);
  t_stage = std::chrono::steady_clock::now();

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

  r.times.fusion_s = secondsSince(t_stage);
  t_stage = std::chrono::steady_clock::now();

  // Exports are written beside the metrics (they read only the .tum files already written).
  std::vector<fs::path> exported;
  std::future<void> exports;
  if (opt.exports)
    exports = std::async(std::launch::async, [&] {
      const std::pair<const char*, const data::Trajectory*> all[] = {
          {"camera", r.camera ? &*r.camera : nullptr}, {"odometry", &r.odometry_world}, {"fused", r.fused ? &*r.fused : nullptr}};
      for (const auto& [name, t] : all) {
        if (!t) continue;
        const std::string n(name);
        const fs::path kitti = opt.out / (n + "_kitti.txt"), times = opt.out / (n + "_times.txt");
        writeKitti(*t, kitti.string() + ".tmp", times.string() + ".tmp");
        fs::rename(kitti.string() + ".tmp", kitti);
        fs::rename(times.string() + ".tmp", times);
        exported.push_back(kitti);
        exported.push_back(times);
        writeAtomically(opt.out / (n + "_euroc.csv"), [&](const fs::path& p) { writeEurocCsv(*t, p); }, exported);
      }
    });

  // Metrics from the files as written (so they equal `omniloc evaluate` on them).
  if (d.groundtruth) {
    for (const char* name : {"camera", "odometry", "fused"}) {
      const fs::path file = opt.out / (std::string(name) + ".tum");
      if (!fs::exists(file)) continue;
      const data::Trajectory est = data::readTum(file);
      if (est.empty()) {  // a video without poses: already a failure
        note(r, fmt::format("{} is empty: not scored", file.filename().string()));
        continue;
      }
      for (data::Alignment a : {data::Alignment::kNone, data::Alignment::kSE2}) {
        data::EvaluateOptions eo = r.metric_options;
        eo.alignment = a;
        try {
          r.metrics[name][data::toString(a)] = data::evaluate(*d.groundtruth, est, eo);
        } catch (const std::invalid_argument& e) {
          if (a == data::Alignment::kNone)  // one failure per trajectory: the reason is the same for se2
            fail(r, opt.allow_fallback,
                 fmt::format("{}: {} not scored against it: {}", (d.folder / "groundtruth.tum").string(),
                             file.string(), e.what()));
        }
      }
    }
  }
  if (exports.valid()) exports.get();
  r.written.insert(r.written.end(), exported.begin(), exported.end());

  if (opt.rawlog) {
    std::vector<std::string> files;
    data::FrameLog frames;
    if (r.track && d.frames) {
      for (size_t k = 0; k < r.track->frames; ++k) {
        frames.frame.push_back(d.frames->frame[k]);
        frames.t_camera_s.push_back(d.frames->t_camera_s[k]);
        files.push_back(fmt::format("frame_{:06d}.png", d.frames->frame[k]));
      }
    }
    writeAtomically(opt.out / "replay.rawlog",
                    [&](const fs::path& p) {
                      writeRawlog(r.odometry_world, frames, r.time_offset_s, d.camera ? *d.camera : data::CameraModel{},
                                  files, p);
                    },
                    r.written);
  }

  r.times.outputs_s = secondsSince(t_stage);
  r.times.wall_s = secondsSince(t_start);
  writeAtomically(opt.out / "metrics.json", [&](const fs::path& p) { writeMetricsJson(r, p, opt.allow_fallback); },
                  r.written);
  if (opt.report)
    writeAtomically(opt.out / "report.html", [&](const fs::path& p) { writeReport(r, p); }, r.written);
  return r;
}

void writeKitti(const data::Trajectory& t, const std::filesystem::path& poses, const std::filesystem::path& times) {
  auto p = fmt::output_file(poses.string());
  auto q = fmt::output_file(times.string());
  for (size_t k = 0; k < t.size(); ++k) {
    const mrpt::math::TPose2D& T = t.T_world_body[k];
    const double c = std::cos(T.phi), s = std::sin(T.phi);
    p.print("{:.9e} {:.9e} 0 {:.9e} {:.9e} {:.9e} 0 {:.9e} 0 0 1 0\n", c, -s, T.x, s, c, T.y);
    q.print("{:.9f}\n", t.t_s[k]);
  }
}

void writeEurocCsv(const data::Trajectory& t, const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n");
  for (size_t k = 0; k < t.size(); ++k) {
    const mrpt::math::TPose2D& T = t.T_world_body[k];
    f.print("{},{:.9f},{:.9f},0,{:.9f},0,0,{:.9f}\n", std::llround(t.t_s[k] * 1e9), T.x, T.y, std::cos(T.phi / 2),
            std::sin(T.phi / 2));
  }
}

void writeMetricsJson(const ReplayResult& r, const std::filesystem::path& path, bool fallback_allowed) {
  nlohmann::json j;
  j["dataset"] = r.dataset.folder.string();
  j["reference"] = r.dataset.groundtruth ? nlohmann::json((r.dataset.folder / "groundtruth.tum").string()) : nullptr;
  j["clock"] = "encoder";
  j["camera_time_offset_s"] = r.time_offset_s;
  const data::EncoderLog& e = r.dataset.encoders;
  j["encoders"] = {{"samples", e.t_encoder_s.size()},
                   {"duration_s", e.t_encoder_s.empty() ? 0.0 : e.t_encoder_s.back() - e.t_encoder_s.front()},
                   {"glitches", r.odometry.decoded.glitches.size()},
                   {"held_samples", r.odometry.held_samples}};
  if (r.track)
    j["frames"] = {{"in_video", r.dataset.frames ? r.dataset.frames->size() : 0},
                   {"processed", r.track->frames},
                   {"posed", r.camera ? r.camera->size() : 0},
                   {"three_leds", r.track->three_leds},
                   {"two_leds", r.track->two_leds}};
  else
    j["frames"] = nullptr;
  if (r.track && r.track->apriltag > 0) j["frames"]["apriltag"] = r.track->apriltag;
  double slip_s = 0;
  for (const odometry::SlipInterval& s : r.odometry.slips) slip_s += s.t_end_s - s.t_start_s;
  j["slips"] = {{"intervals", r.odometry.slips.size()}, {"total_s", slip_s},
                {"noise_model", odometry::describe(r.odometry.slip_noise)}};
  nlohmann::json c = {{"source", r.calibration_source}};
  std::vector<double> radii;
  for (const data::WheelGeometry& w : r.platform.layout()) radii.push_back(w.radius_m);
  c["wheel_radii_m"] = radii;  // in use
  c["half_base_m"] = r.platform.half_base_m;
  if (r.calibration) {
    if (!r.calibration->wheel_radii_sigma_m.empty()) c["wheel_radii_sigma_m"] = r.calibration->wheel_radii_sigma_m;
    if (r.calibration->half_base_sigma_m) c["half_base_sigma_m"] = *r.calibration->half_base_sigma_m;
    if (r.calibration->camera_time_offset_sigma_s) c["camera_time_offset_sigma_s"] = *r.calibration->camera_time_offset_sigma_s;
  }
  j["calibration"] = c;
  const StageTimes& t = r.times;
  j["times_s"] = {{"load", t.load_s},         {"video", t.video_s},       {"decode", t.decode_s},
                  {"track", t.track_s},       {"calibrate", t.calibrate_s},
                  {"odometry", t.odometry_s}, {"fusion", t.fusion_s}, {"outputs", t.outputs_s},
                  {"wall", t.wall_s}};
  j["interrupted"] = r.interrupted;
  j["notes"] = r.notes;
  j["failures"] = r.failures;
  j["failures_allowed"] = fallback_allowed;
  nlohmann::json& tr = j["trajectories"];
  tr = nlohmann::json::object();
  for (const auto& [name, by_alignment] : r.metrics)
    for (const auto& [alignment, result] : by_alignment) tr[name][alignment] = nlohmann::json::parse(data::toJsonString(result));
  std::ofstream out(path);
  if (!out) throw std::runtime_error(fmt::format("{}: cannot write file", path.string()));
  out << j.dump(2) << "\n";
}

}  // namespace omniloc::replay
