#include <omniloc/data/calibration.h>
#include <omniloc/data/error.h>
#include <omniloc/live/live.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_window.h>
#include <omniloc/odometry/twist_solver.h>
#include <omniloc/render/camera_render.h>
#include <omniloc/vision/detector.h>
#include <omniloc/vision/pose_tracker.h>

#include "models.h"

#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <opencv2/highgui.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

namespace omniloc::live {
namespace {
using Clock = std::chrono::steady_clock;
}

LiveTracker::LiveTracker(const data::Platform& platform, const data::CameraModel& camera, const LiveOptions& options)
    : LiveTracker(platform, options, vision::makePoseTracker(camera, platform, options.tracker)) {}

LiveTracker::LiveTracker(const data::Platform& platform, const LiveOptions& options)
    : LiveTracker(platform, options, nullptr) {}

LiveTracker::LiveTracker(const data::Platform& platform, const LiveOptions& options,
                         std::unique_ptr<vision::PoseTracker> tracker)
    : platform_(platform),
      options_(options),
      tracker_(std::move(tracker)),
      estimator_(options.online),
      kinematics_(platform.layout()),
      travel_(platform) {
  if (!tracker_) prior_.emplace(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
  slip_.residual_rad.assign(static_cast<size_t>(platform.wheelCount()), 0.0);
  slip_.level.assign(static_cast<size_t>(platform.wheelCount()), 0.0);
  slip_.z_threshold = odometry::slipThreshold(options.slip.false_alarms_per_hour, options.slip.window_s);
  slip_noise_ = options.fixed_slip_noise ? *options.fixed_slip_noise
                                         : odometry::nominalSlipNoise(platform, options.slip.radius_tolerance);
  if (platform.wheelCount() == 4)
    slip_window_.emplace(odometry::SlipWindowModel(odometry::nullVector(kinematics_.J_wheels_twist()), slip_noise_,
                                                   slip_.z_threshold),
                         options.slip.window_s);
}

void LiveTracker::addEncoder(const EncoderSample& s) {
  const int n = platform_.wheelCount();
  if (static_cast<int>(s.ticks.size()) != n) throw std::invalid_argument("LiveTracker: wrong number of counters");
  if (!last_) {
    last_ = s;
    if (prior_) estimator_.initialize(s.t_encoder_s, prior_->first, prior_->second);
    else estimator_.addOdometry(s.t_encoder_s, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
    return;
  }
  const double q = platform_.radPerCount();
  Eigen::VectorXd dtheta(n);
  for (int i = 0; i < n; ++i)
    dtheta(i) = static_cast<double>(odometry::countDelta(last_->ticks[static_cast<size_t>(i)],
                                                         s.ticks[static_cast<size_t>(i)], platform_.encoder_bits)) * q;
  const double dt = s.t_encoder_s - last_->t_encoder_s;
  travel_.apply(dt, dtheta.data());
  last_ = s;
  const Eigen::Matrix3Xd& Jp = kinematics_.J_twist_wheels();
  const Eigen::Vector3d xi = kinematics_.bodyIncrement(dtheta);
  Eigen::Matrix3d Q = odometry::incrementCovariance(Jp, dtheta, q, options_.radius_sigma);
  if (slip_window_) {
    // slip.h's window test over the last slip.window_s (slip_window.h). The residual is
    // e = s n, so wheel i's windowed sum is n_i S and its level |n_i S| / (z* sigma |n_i|).
    learnSlipNoise(s.t_encoder_s, dt, dtheta.data());
    slip_window_->push(s.t_encoder_s, dtheta.data());
    const double S = slip_window_->sum(), sigma = std::sqrt(slip_window_->variance());
    slip_.z = std::abs(S) / sigma;
    for (int i = 0; i < n; ++i) {
      const double n_i = slip_window_->model().n[i];
      slip_.residual_rad[static_cast<size_t>(i)] = n_i * S;
      slip_.level[static_cast<size_t>(i)] = std::abs(n_i) > 1e-9 ? std::abs(S) / (slip_.z_threshold * sigma) : 0.0;
    }
    if (slip_.slipping()) Q *= options_.slip_inflation;
  }
  estimator_.addOdometry(s.t_encoder_s, xi, Q);
}

// The slip noise model learned on the stream (LiveOptions::slip.noise): the window length in
// samples from the median of the first 100 sample periods, as slipNoiseModel takes it from the
// recording's; a refit every slip_refit_s.
void LiveTracker::learnSlipNoise(double t_s, double dt_s, const double* dtheta) {
  if (options_.slip.noise == odometry::SlipNoise::nominal || options_.fixed_slip_noise) return;
  if (!learner_) {
    first_dt_.push_back(dt_s);
    if (first_dt_.size() < 100) return;
    std::nth_element(first_dt_.begin(), first_dt_.begin() + 50, first_dt_.end());
    const double dt_med = first_dt_[50];
    if (!(dt_med > 0)) return;  // a stream without time: stay nominal
    const long W = std::max(1L, std::lround(options_.slip.window_s / dt_med));
    const double window = static_cast<double>(W) * dt_med;
    learner_.emplace(platform_, options_.slip, W, window,
                     static_cast<size_t>(std::max(1.0, std::ceil(options_.slip_learn_history_s / window))));
    std::vector<double>().swap(first_dt_);
    next_refit_s_ = t_s + std::max(options_.slip_refit_s, options_.slip_learn_after_s);
  }
  learner_->add(dtheta);
  if (t_s < next_refit_s_) return;
  next_refit_s_ = t_s + options_.slip_refit_s;
  odometry::SlipNoiseModel m = learner_->fit();
  if (m.kind != slip_noise_.kind)
    spdlog::info("slip test noise model at t = {:.1f} s: {}", t_s, odometry::describe(m));
  if (m.kind == odometry::SlipNoise::learned || slip_noise_.kind == odometry::SlipNoise::learned)
    slip_window_->setModel(odometry::SlipWindowModel(odometry::nullVector(kinematics_.J_wheels_twist()), m,
                                                     slip_.z_threshold));
  slip_noise_ = std::move(m);
}

void LiveTracker::setPrior(const Eigen::Vector3d& x_world, const Eigen::Matrix3d& covariance) {
  if (last_) throw std::logic_error("LiveTracker::setPrior after the first encoder sample");
  prior_ = std::make_pair(x_world, covariance);
}

FrameResult LiveTracker::addFrame(const cv::Mat& frame, double t_camera_s) {
  if (!tracker_) throw std::logic_error("LiveTracker::addFrame: made without a camera");
  FrameResult out;
  out.t_camera_s = t_camera_s;
  out.track = tracker_->track(frame, t_camera_s);
  if (out.track.has_pose()) {
    const mrpt::math::TPose2D& p = out.track.T_world_body;
    const Eigen::Vector3d floor(options_.camera_sigma_xy_m, options_.camera_sigma_xy_m, options_.camera_sigma_phi_rad);
    estimator_.addCamera(t_camera_s + options_.time_offset_s, Eigen::Vector3d(p.x, p.y, p.phi),
                         out.track.covariance + Eigen::Matrix3d(floor.array().square().matrix().asDiagonal()));
  }
  out.fused_valid = estimator_.valid();
  if (estimator_.rejected() != rejected_) {
    rejected_ = estimator_.rejected();
    spdlog::debug("frame at t_camera {:.6f}: camera pose rejected by the EKF gate ({} so far)", t_camera_s, rejected_);
  }
  if (out.fused_valid) out.fused = estimator_.estimate();
  return out;
}

Recorder::Recorder(const std::filesystem::path& dir, const data::Platform& platform,
                   const std::optional<data::CameraModel>& camera, double fps)
    : dir_(dir), fps_(fps), wheels_(platform.wheelCount()) {
  namespace fs = std::filesystem;
  for (const char* f : {"encoders.csv", "frames.csv", "video.mkv"})
    if (fs::exists(dir / f)) throw data::InputError((dir / f).string(), 0, "--record", "exists: record into a new folder");
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw data::InputError(dir.string(), 0, "--record", ec.message());
  data::writePlatform(platform, dir / "platform.yaml");
  if (camera) {
    data::writeCamera(*camera, dir / "camera.yaml");
    frames_file_ = std::fopen((dir / "frames.csv").c_str(), "w");
  }
  encoders_file_ = std::fopen((dir / "encoders.csv").c_str(), "w");
  if ((camera && !frames_file_) || !encoders_file_) {
    close();
    throw data::InputError(dir.string(), 0, "--record", "cannot create frames.csv / encoders.csv");
  }
  if (frames_file_) std::fputs("frame,t\n", frames_file_), std::fflush(frames_file_);
  std::fputs("t", encoders_file_);
  for (int i = 1; i <= wheels_; ++i) std::fprintf(encoders_file_, ",enc%d", i);
  std::fputs("\n", encoders_file_);
  std::fflush(encoders_file_);
}

Recorder::~Recorder() { close(); }

void Recorder::addFrame(const cv::Mat& frame, int64_t index, double t_camera_s) {
  if (!frames_file_) throw std::logic_error("Recorder::addFrame: recording without a camera");
  if (!video_.isOpened()) {
    const std::filesystem::path path = dir_ / "video.mkv";
    video_.open(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), fps_, frame.size(),
                frame.channels() == 3);
    if (!video_.isOpened()) throw data::InputError(path.string(), 0, "--record", "cannot open an FFV1 video writer");
  }
  video_.write(frame);
  fmt::print(frames_file_, "{},{:.6f}\n", index, t_camera_s);
  std::fflush(frames_file_);
  ++frames_;
}

void Recorder::addEncoder(const EncoderSample& s) {
  fmt::print(encoders_file_, "{:.6f}", s.t_encoder_s);
  for (int64_t v : s.ticks) fmt::print(encoders_file_, ",{}", v);
  std::fputs("\n", encoders_file_);
  std::fflush(encoders_file_);
  ++samples_;
}

void Recorder::close() {
  if (video_.isOpened()) video_.release();
  if (frames_file_) std::fclose(frames_file_), frames_file_ = nullptr;
  if (encoders_file_) std::fclose(encoders_file_), encoders_file_ = nullptr;
}

cv::Mat drawOverlay(const cv::Mat& frame, const data::Platform& platform, const data::CameraModel& camera,
                    const OverlayState& st) {
  cv::Mat img;
  cv::Mat frame8 = frame;
  if (frame.depth() == CV_16U) frame.convertTo(frame8, CV_8U, 1.0 / 256);
  if (frame8.channels() == 1) cv::cvtColor(frame8, img, cv::COLOR_GRAY2BGR);
  else img = frame8.clone();
  const cv::Scalar yellow(0, 220, 255), green(80, 220, 80), red(60, 60, 255), white(255, 255, 255), cyan(255, 200, 0);
  auto px = [](const Eigen::Vector2d& p) { return cv::Point(cvRound(p.x()), cvRound(p.y())); };
  auto project = [&](double x, double y) {
    return render::projectWorldPoint(camera, Eigen::Vector3d(x, y, platform.led_height_m));
  };
  for (const vision::Spot& s : vision::detectSpots(frame)) cv::circle(img, px(s.centre_px), 7, yellow, 1, cv::LINE_AA);
  for (size_t i = 1; i < st.trail_world_m.size(); ++i)
    cv::line(img, px(project(st.trail_world_m[i - 1].x(), st.trail_world_m[i - 1].y())),
             px(project(st.trail_world_m[i].x(), st.trail_world_m[i].y())), cyan, 1, cv::LINE_AA);
  std::string pose_text = "no pose";
  if (st.result) {
    const vision::TrackResult& r = st.result->track;
    std::vector<cv::Point> tri;
    for (int i = 0; i < 3; ++i)
      if (r.led_used[static_cast<size_t>(i)]) tri.push_back(px(r.led_px[static_cast<size_t>(i)]));
    if (tri.size() >= 2) cv::polylines(img, tri, tri.size() == 3, green, 1, cv::LINE_AA);
    std::vector<cv::Point> tag;
    for (const Eigen::Vector2d& p : r.marker_corners_px) tag.push_back(px(p));
    if (!tag.empty()) cv::polylines(img, tag, true, green, 2, cv::LINE_AA);
    for (int i = 0; i < 3; ++i) {
      if (!r.led_used[static_cast<size_t>(i)]) continue;
      const cv::Point p = px(r.led_px[static_cast<size_t>(i)]);
      cv::circle(img, p, 4, green, 2, cv::LINE_AA);
      cv::putText(img, std::to_string(i + 1), p + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.5, green, 1, cv::LINE_AA);
    }
    if (r.has_pose()) {
      const mrpt::math::TPose2D& T = r.T_world_body;
      const cv::Point c = px(project(T.x, T.y));
      cv::arrowedLine(img, c, px(project(T.x + 0.15 * std::cos(T.phi), T.y + 0.15 * std::sin(T.phi))), red, 2,
                      cv::LINE_AA);
      pose_text = fmt::format("camera x {:+.4f} m  y {:+.4f} m  phi {:+.2f} deg  ({})", T.x, T.y, T.phi * 180 / M_PI,
                              r.status == vision::TrackStatus::kThreeLeds  ? "3 LEDs"
                              : r.status == vision::TrackStatus::kAprilTag ? "AprilTag"
                                                                           : "2 LEDs");
    } else {
      pose_text = "no pose: " + r.reason;
    }
  }
  int y = 18;
  auto text = [&](const std::string& s, const cv::Scalar& colour) {
    cv::putText(img, s, cv::Point(8, y), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
    cv::putText(img, s, cv::Point(8, y), cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
    y += 18;
  };
  text(pose_text, white);
  if (st.result && st.result->fused_valid) {
    const Eigen::Vector3d& x = st.result->fused.x_world;
    text(fmt::format("fused  x {:+.4f} m  y {:+.4f} m  phi {:+.2f} deg  sd {:.2f} mm", x(0), x(1), x(2) * 180 / M_PI,
                     1e3 * std::sqrt(std::max(0.0, st.result->fused.covariance(0, 0)))),
         white);
  }
  text(fmt::format("latency {:.2f} ms   {:.1f} fps   frame {}   bad encoder lines {}", st.latency_ms, st.fps, st.frames,
                   st.malformed_lines),
       white);
  if (st.recording) text("REC", red);
  if (st.paused) text("PAUSED (space)", yellow);
  if (st.slip) {
    // One bar per wheel: windowed residual against the slip threshold (half height = z*).
    const int base = img.rows - 12, h_max = 60;
    for (size_t i = 0; i < st.slip->level.size(); ++i) {
      const int h = static_cast<int>(0.5 * h_max * std::min(2.0, st.slip->level[i]));
      const int x0 = 10 + static_cast<int>(i) * 26;
      cv::rectangle(img, cv::Point(x0, base - h_max), cv::Point(x0 + 18, base), white, 1);
      cv::rectangle(img, cv::Point(x0 + 1, base - h), cv::Point(x0 + 17, base), st.slip->slipping() ? red : green,
                    cv::FILLED);
      cv::line(img, cv::Point(x0 - 2, base - h_max / 2), cv::Point(x0 + 20, base - h_max / 2), yellow, 1);
      cv::putText(img, fmt::format("w{}", i + 1), cv::Point(x0, base - h_max - 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, white,
                  1, cv::LINE_AA);
    }
    cv::putText(img, fmt::format("slip z {:.1f} / {:.1f}", st.slip->z, st.slip->z_threshold),
                cv::Point(10 + 26 * static_cast<int>(st.slip->residual_rad.size()), base), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                st.slip->slipping() ? red : white, 1, cv::LINE_AA);
  }
  return img;
}

void printTumLine(double t_s, const Eigen::Vector3d& x) {
  fmt::print("{:.6f} {:.9f} {:.9f} 0 0 0 {:.12f} {:.12f}\n", t_s, x(0), x(1), std::sin(0.5 * x(2)), std::cos(0.5 * x(2)));
  std::fflush(stdout);
}

LiveModels loadLiveModels(const LiveConfig& cfg, const SimRun* sim, bool with_camera) {
  LiveModels m;
  m.options = cfg.options;
  if (sim) {
    m.platform = sim->config.nominal;
    m.camera = sim->camera;
    m.options.time_offset_s = sim->config.camera.time_offset_s;
  } else {
    if (cfg.platform_file.empty()) throw data::InputError("--platform", 0, "", "needed unless --camera sim:SCENARIO");
    m.platform = data::readPlatform(cfg.platform_file);
    if (with_camera) {
      if (cfg.camera_file.empty()) throw data::InputError("--camera-model", 0, "", "needed unless --camera sim:SCENARIO");
      m.camera = data::readCamera(cfg.camera_file);
    }
  }
  m.recorded_platform = m.platform;
  // Calibrated radii: fusion::IncrementOptions. Uncalibrated: a radius error of
  // slip.radius_tolerance (1 %) is systematic; the ~7 samples between frames add up coherently,
  // so the white per-sample sigma is ~3x that (sqrt(7) ~ 2.6). At 0.01 the square scenario
  // gates 65 of 300 frames (13 resets), at 0.03 none.
  m.options.radius_sigma = cfg.radius_sigma.value_or(3 * m.options.slip.radius_tolerance);
  if (!cfg.calib_file.empty()) {
    const data::Calibration calib = data::readCalibration(cfg.calib_file);
    m.platform = data::applyCalibration(m.platform, calib, cfg.calib_file);
    m.options.radius_sigma = cfg.radius_sigma.value_or(fusion::IncrementOptions{}.radius_sigma);
    if (calib.camera_time_offset_s) m.options.time_offset_s = *calib.camera_time_offset_s;
  }
  if (cfg.time_offset_s) m.options.time_offset_s = *cfg.time_offset_s;
  return m;
}

int runLive(const LiveConfig& cfg, const std::atomic<bool>& stop) {
  if (cfg.camera == "none" || !cfg.commands.empty()) return runRobotLoop(cfg, stop);
  std::shared_ptr<SimRun> sim;
  if (!cfg.control.empty()) {
    if (cfg.camera != "sim:" + cfg.control || cfg.encoders != "sim")
      throw data::InputError("--control", 0, cfg.control,
                             fmt::format("needs --camera sim:{} --encoders sim (the platform it drives)", cfg.control));
    sim = makeClosedLoopRun(cfg.control, cfg.seed, cfg.speed, cfg.control_gain_per_s);
  } else if (cfg.camera.starts_with("sim:")) {
    sim = makeSimRun(cfg.camera.substr(4), cfg.seed, cfg.speed);
  }
  LiveModels models = loadLiveModels(cfg, sim.get(), true);
  const data::Platform& platform = models.platform;
  const data::Platform& recorded_platform = models.recorded_platform;
  const data::CameraModel& camera = *models.camera;
  const LiveOptions& options = models.options;
  vision::requireMarker(platform, cfg.platform_file);
  if (cfg.print != "camera" && cfg.print != "fused") throw data::InputError("--print", 0, cfg.print, "camera or fused");

  std::unique_ptr<EncoderSource> encoders = openEncoderSource(cfg.encoders, platform.wheelCount(), cfg.max_consecutive_bad, sim, cfg.speed);
  std::unique_ptr<CameraSource> cam = openCameraSource(cfg.camera, sim, cfg.speed);
  LiveTracker live(platform, camera, options);
  if (sim && sim->loop)
    sim->estimate = [&live](double& t_s, Eigen::Vector3d& x_world) {
      if (!live.estimator().valid()) return false;
      t_s = live.estimator().estimate().t_s, x_world = live.estimator().estimate().x_world;
      return true;
    };
  std::unique_ptr<Recorder> recorder;
  bool recording = false;
  auto startRecording = [&] {
    if (!recorder) {
      const std::string dir = !cfg.record_dir.empty() ? cfg.record_dir
                                                      : fmt::format("live-{}", std::chrono::duration_cast<std::chrono::seconds>(
                                                                                   std::chrono::system_clock::now().time_since_epoch())
                                                                                   .count());
      recorder = std::make_unique<Recorder>(dir, recorded_platform, camera, cam->fps());
      spdlog::info("recording into {}", dir);
    }
    recording = true;
  };
  if (!cfg.record_dir.empty()) startRecording();
  const char* kWindow = "omniloc live";
  if (!cfg.headless) cv::namedWindow(kWindow, cv::WINDOW_AUTOSIZE);

  OverlayState overlay;
  std::deque<std::pair<double, Eigen::Vector2d>> trail;
  std::vector<EncoderSample> samples;
  cv::Mat frame, last_frame;
  FrameResult last_result;
  double t_camera = 0, t_first = 0, fps = 0, latency_sum = 0, latency_max = 0;
  size_t frames = 0, poses = 0, encoder_samples = 0;
  bool paused = false, ended_by_source = false, warned_no_encoders = false;
  Clock::time_point last_arrival;
  while (!stop) {
    if (!cam->read(frame, t_camera)) {
      ended_by_source = true;
      break;
    }
    const Clock::time_point arrival = Clock::now();
    if (frame.cols != camera.image_width || frame.rows != camera.image_height)
      throw data::InputError(sim ? "camera.yaml" : cfg.camera_file, 0, "image_width",
                             fmt::format("{}x{} but {} delivers {}x{} frames", camera.image_width, camera.image_height,
                                         cam->name(), frame.cols, frame.rows));
    if (frames == 0) t_first = t_camera;
    if (cfg.duration_s > 0 && t_camera - t_first > cfg.duration_s) break;
    samples.clear();
    encoders->poll(samples);
    for (const EncoderSample& s : samples) {
      live.addEncoder(s);
      if (recording) recorder->addEncoder(s);
    }
    encoder_samples += samples.size();
    if (encoder_samples == 0 && !warned_no_encoders && t_camera - t_first > 2.0) {
      warned_no_encoders = true;
      spdlog::warn("{}: no encoder sample in the first 2 s of frames: no fused estimate until one arrives",
                   encoders->name());
    }
    const FrameResult result = live.addFrame(frame, t_camera);
    const double latency_s = std::chrono::duration<double>(Clock::now() - arrival).count();
    // Pose out.
    if (cfg.headless) {
      if (cfg.print == "camera" && result.track.has_pose()) {
        const mrpt::math::TPose2D& p = result.track.T_world_body;
        printTumLine(t_camera + options.time_offset_s, Eigen::Vector3d(p.x, p.y, p.phi));
      } else if (cfg.print == "fused" && result.fused_valid) {
        printTumLine(result.fused.t_s, result.fused.x_world);
      }
    }
    if (recording) recorder->addFrame(frame, static_cast<int64_t>(frames), t_camera);
    ++frames;
    poses += result.track.has_pose();
    latency_sum += latency_s, latency_max = std::max(latency_max, latency_s);
    if (frames > 1) {
      const double dt = std::chrono::duration<double>(arrival - last_arrival).count();
      if (dt > 0) fps = fps > 0 ? 0.9 * fps + 0.1 / dt : 1.0 / dt;
    }
    last_arrival = arrival;
    if (result.fused_valid) trail.emplace_back(t_camera, result.fused.x_world.head<2>());
    else if (result.track.has_pose()) trail.emplace_back(t_camera, Eigen::Vector2d(result.track.T_world_body.x, result.track.T_world_body.y));
    while (!trail.empty() && trail.front().first < t_camera - options.trail_s) trail.pop_front();
    const bool want_overlay = !cfg.headless || !cfg.screenshot.empty();
    if (want_overlay) {
      last_frame = frame.clone();
      last_result = result;
      overlay.latency_ms = 1e3 * latency_s, overlay.fps = fps, overlay.frames = frames;
      overlay.recording = recording, overlay.paused = paused, overlay.malformed_lines = encoders->malformed();
    }
    if (!cfg.headless) {
      if (!paused) {
        overlay.result = &last_result, overlay.slip = &live.slip();
        overlay.trail_world_m.clear();
        for (const auto& [t, p] : trail) overlay.trail_world_m.push_back(p);
        cv::imshow(kWindow, drawOverlay(last_frame, platform, camera, overlay));
      }
      const int key = cv::waitKey(1) & 0xff;
      if (key == 'q' || key == 27) break;
      if (key == ' ') paused = !paused;
      if (key == 'r') {
        if (recording) recording = false, spdlog::info("recording paused ({} frames so far)", recorder->frames());
        else startRecording();
      }
    }
  }
  if (stop) spdlog::info("interrupted: closing files");
  if (ended_by_source) {
    if (sim) spdlog::info("{}: the simulation ended after {} frames", cam->name(), frames);
    else spdlog::warn("{}: camera stopped delivering frames after {} frames", cam->name(), frames);
  }
  // Samples that arrived with the last frame still go into the recording.
  if (recorder) {
    if (recording && !stop) {
      samples.clear();
      encoders->poll(samples);
      for (const EncoderSample& s : samples) recorder->addEncoder(s);
    }
    recorder->close();
    spdlog::info("recorded {} frames and {} encoder samples into {}", recorder->frames(), recorder->samples(),
                 recorder->dir().string());
  }
  if (!cfg.screenshot.empty() && frames > 0) {
    overlay.result = &last_result, overlay.slip = &live.slip();
    overlay.trail_world_m.clear();
    for (const auto& [t, p] : trail) overlay.trail_world_m.push_back(p);
    if (!cv::imwrite(cfg.screenshot, drawOverlay(last_frame, platform, camera, overlay),
                     {cv::IMWRITE_PNG_COMPRESSION, 9}))
      throw data::InputError(cfg.screenshot, 0, "--screenshot", "cannot write the image");
  }
  if (!cfg.headless) cv::destroyAllWindows();
  if (sim) sim->estimate = nullptr;  // it refers to `live`
  const fusion::OnlineEstimator& est = live.estimator();
  spdlog::info("{} frames, {} camera poses, {} encoder samples; latency frame arrival -> pose mean {:.3f} ms, max {:.3f} ms; EKF {} "
               "accepted, {} rejected, {} resets; {} malformed encoder lines skipped",
               frames, poses, encoder_samples, frames ? 1e3 * latency_sum / static_cast<double>(frames) : 0.0, 1e3 * latency_max,
               est.accepted(), est.rejected(), est.resets(), encoders->malformed());
  if (sim && sim->loop) {
    // Closed-loop result against the simulator's truth: how well the platform followed the
    // reference on the live estimate (after the first second).
    double se = 0, worst = 0;
    size_t n = 0;
    const data::Trajectory& truth = sim->result.truth_1khz;
    for (size_t k = 0; k < truth.size(); ++k) {
      if (truth.t_s[k] < 1.0) continue;
      const Eigen::Vector3d x_d = sim->config.reference.sample(truth.t_s[k]).x_world;
      const double e = std::hypot(truth.T_world_body[k].x - x_d(0), truth.T_world_body[k].y - x_d(1));
      se += e * e, worst = std::max(worst, e), ++n;
    }
    spdlog::info("control: {} s driven on the live estimate; true position error vs the reference rms {:.2f} mm, max "
                 "{:.2f} mm",
                 truth.size() ? truth.t_s.back() : 0.0, n ? 1e3 * std::sqrt(se / static_cast<double>(n)) : 0.0,
                 1e3 * worst);
  }
  if (frames == 0) {
    spdlog::error("{}: the camera delivered no frame", cam->name());
    return 3;
  }
  return 0;
}

}  // namespace omniloc::live
