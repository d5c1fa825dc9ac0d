// The encoder-driven loop of `omniloc live` (live.h, runRobotLoop): odometry or fused feedback,
// wheel commands to a real robot, watchdogs.
#include <omniloc/controller/feedback.h>
#include <omniloc/controller/position_control.h>
#include <omniloc/controller/rate_control.h>
#include <omniloc/data/error.h>
#include <omniloc/live/commands.h>
#include <omniloc/live/live.h>
#include <omniloc/vision/pose_tracker.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <thread>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "models.h"

namespace omniloc::live {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

// Latencies in 10 us bins up to 100 ms (the last bin holds everything above): constant memory
// for runs of any length.
class LatencyHistogram {
 public:
  void add(double s) {
    const size_t bin = std::min(bins_.size() - 1, static_cast<size_t>(std::max(0.0, s) / kBin_s));
    ++bins_[bin], ++count_, sum_ += s, max_ = std::max(max_, s);
  }
  size_t count() const { return count_; }
  double mean_ms() const { return count_ ? 1e3 * sum_ / static_cast<double>(count_) : 0.0; }
  double max_ms() const { return 1e3 * max_; }
  // Upper edge of the bin that holds quantile p.
  double quantile_ms(double p) const {
    size_t seen = 0;
    const double want = p * static_cast<double>(count_);
    for (size_t i = 0; i < bins_.size(); ++i)
      if (static_cast<double>(seen += bins_[i]) >= want) return 1e3 * kBin_s * static_cast<double>(i + 1);
    return max_ms();
  }

 private:
  static constexpr double kBin_s = 1e-5;
  std::array<size_t, 10000> bins_{};
  size_t count_ = 0;
  double sum_ = 0, max_ = 0;
};

// The camera read on its own thread (read() blocks); the loop takes what has arrived.
class FrameQueue {
 public:
  explicit FrameQueue(CameraSource& camera) : thread_([this, &camera] { run(camera); }) {}
  ~FrameQueue() {
    done_ = true;
    thread_.join();
  }
  struct Frame {
    cv::Mat image;
    double t_camera_s;
    int64_t index;
  };
  // Frames that arrived since the last call; frames beyond kMax waiting are dropped (counted).
  std::deque<Frame> take() {
    std::lock_guard<std::mutex> lock(mutex_);
    return std::exchange(frames_, {});
  }
  bool ended() const { return ended_; }
  size_t dropped() const { return dropped_; }

 private:
  static constexpr size_t kMax = 4;
  void run(CameraSource& camera) {
    for (int64_t k = 0; !done_; ++k) {
      Frame f{cv::Mat(), 0, k};
      if (!camera.read(f.image, f.t_camera_s)) break;
      std::lock_guard<std::mutex> lock(mutex_);
      frames_.push_back(std::move(f));
      while (frames_.size() > kMax) frames_.pop_front(), ++dropped_;
    }
    ended_ = true;
  }
  std::mutex mutex_;
  std::deque<Frame> frames_;
  std::atomic<bool> done_{false}, ended_{false};
  std::atomic<size_t> dropped_{0};
  std::thread thread_;
};

}  // namespace

int runRobotLoop(const LiveConfig& cfg, const std::atomic<bool>& stop) {
  const bool with_camera = cfg.camera != "none", driving = !cfg.commands.empty();
  if (cfg.camera.starts_with("sim:") || cfg.encoders == "sim")
    throw data::InputError(driving ? "--commands" : "--camera", 0, driving ? cfg.commands : cfg.camera,
                           "drives a real robot, not the simulator: for a simulated closed loop use --control SCENARIO "
                           "--camera sim:SCENARIO --encoders sim; scripts/robot-sim.py plays a robot over UDP");
  if (driving && cfg.control.empty())
    throw data::InputError("--control", 0, "", "--commands needs the path to drive: --control square:0.5 (or line:DX,DY, spin:DEG, paper-exp1, paper-exp2)");
  if (!driving && !cfg.control.empty())
    throw data::InputError("--control", 0, cfg.control, "with --camera none, --control drives a robot through --commands");
  const LiveModels m = loadLiveModels(cfg, nullptr, with_camera);
  if (with_camera) vision::requireMarker(m.platform, cfg.platform_file);
  const int wheels = m.platform.wheelCount();
  const controller::MotionLimits limits{cfg.max_speed_mps, cfg.max_accel_mps2, controller::MotionLimits{}.omega_max_radps,
                                        controller::MotionLimits{}.alpha_max_radps2};
  if (driving) {
    try {  // the spec's errors before anything moves
      (void)controller::pathFromSpec(cfg.control, Eigen::Vector3d::Zero(), limits);
    } catch (const std::invalid_argument& e) {
      throw data::InputError("--control", 0, cfg.control, e.what());
    }
  }

  if (!cfg.headless && !with_camera) spdlog::info("--camera none: no window (nothing to show); poses on stdout with --headless");
  std::unique_ptr<EncoderSource> encoders = openEncoderSource(cfg.encoders, wheels, cfg.max_consecutive_bad, nullptr, cfg.speed);
  std::unique_ptr<CommandSink> sink = driving ? openCommandSink(cfg.commands, cfg.command_rate_hz, wheels) : nullptr;
  // Closed on every way out (flushed line by line: nothing sent is lost on an error).
  struct Close {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  const std::unique_ptr<std::FILE, Close> log_file(cfg.command_log.empty() ? nullptr
                                                                            : std::fopen(cfg.command_log.c_str(), "w"));
  if (!cfg.command_log.empty() && !log_file)
    throw data::InputError(cfg.command_log, 0, "--command-log", "cannot create the file");
  std::FILE* const log = log_file.get();
  std::unique_ptr<CameraSource> cam = with_camera ? openCameraSource(cfg.camera, nullptr, cfg.speed) : nullptr;
  std::unique_ptr<LiveTracker> live = with_camera ? std::make_unique<LiveTracker>(m.platform, *m.camera, m.options)
                                                  : std::make_unique<LiveTracker>(m.platform, m.options);
  if (!with_camera)
    live->setPrior(Eigen::Vector3d(cfg.start_pose[0], cfg.start_pose[1], cfg.start_pose[2] * std::numbers::pi / 180.0),
                   Eigen::Matrix3d::Zero());
  const controller::WheelRateController control(m.platform, cfg.control_gain_per_s);
  const double kUnbounded = std::numeric_limits<double>::max();
  controller::FeedbackSupervisor supervisor(controller::SupervisorLimits{
      cfg.watchdog_s, with_camera ? cfg.max_position_sigma_m : kUnbounded, with_camera ? 0.05 : kUnbounded});
  std::unique_ptr<Recorder> recorder;
  if (!cfg.record_dir.empty())
    recorder = std::make_unique<Recorder>(cfg.record_dir, m.recorded_platform, m.camera, cam ? cam->fps() : 0.0);

  uint64_t seq = 0;
  size_t samples_in = 0, frames_in = 0, poses = 0;
  auto send = [&](double t_s, const Eigen::VectorXd& rates) {
    WheelCommand c{seq++, t_s, std::vector<double>(rates.data(), rates.data() + rates.size())};
    sink->send(c);
    if (log) std::fputs(formatCommand(c).c_str(), log), std::fflush(log);
  };
  double t_last = 0, t_first = 0, t_next = -std::numeric_limits<double>::infinity(), max_gap = 0;
  auto stopRobot = [&](const std::string& why) {
    if (!sink) return;
    for (int k = 0; k < 3; ++k) send(t_last, Eigen::VectorXd::Zero(wheels));  // UDP may lose one
    spdlog::info("stop sent to {} ({}; {} command lines in all)", sink->name(), why.empty() ? "end" : why, seq);
  };

  std::optional<controller::Path> path;
  double t_path0 = 0;
  LatencyHistogram latency;
  std::vector<EncoderSample> samples;
  int code = 0;
  std::string why;
  const Clock::time_point start = Clock::now();
  Clock::time_point last_arrival = start;
  std::optional<Clock::time_point> first_arrival;
  bool gap_warned = false;
  const double period_s = 1.0 / cfg.command_rate_hz;
  try {
    std::optional<FrameQueue> frames;
    if (cam) frames.emplace(*cam);
    while (true) {
      if (stop) {
        why = "interrupted", code = driving ? 130 : 0;
        break;
      }
      encoders->wait(0.002);
      samples.clear();
      encoders->poll(samples);
      const Clock::time_point now = Clock::now();
      for (const EncoderSample& s : samples) {
        if (samples_in++ == 0) t_first = s.t_encoder_s;
        else max_gap = std::max(max_gap, s.t_encoder_s - t_last);
        t_last = s.t_encoder_s;
        live->addEncoder(s);
        if (recorder) recorder->addEncoder(s);
        if (!sink && cfg.headless && t_last >= t_next && live->estimator().valid()) {  // tracking only: per period
          t_next = t_last + 0.999 * period_s;
          printTumLine(t_last, live->estimator().estimate().x_world);
        }
      }
      if (!samples.empty()) {
        last_arrival = now;
        if (!first_arrival) first_arrival = now;
      }
      if (frames)
        for (FrameQueue::Frame& f : frames->take()) {
          poses += live->addFrame(f.image, f.t_camera_s).track.has_pose();
          if (recorder) recorder->addFrame(f.image, f.index, f.t_camera_s);
          ++frames_in;
        }
      if (!first_arrival) {
        if (seconds(now - start) > cfg.start_timeout_s) {
          why = fmt::format("no encoder sample from {} within {:.1f} s of the start", encoders->name(), cfg.start_timeout_s);
          code = 4;
          break;
        }
        continue;
      }
      if (encoders->finished()) {
        why = fmt::format("{} ended", encoders->name());
        code = driving ? 4 : 0;
        break;
      }
      if (!live->estimator().valid()) {  // with a camera: waiting for its first pose
        if (seconds(now - *first_arrival) > cfg.start_timeout_s) {
          why = fmt::format("no camera pose from {} within {:.1f} s of the first encoder sample ({} frames)", cam->name(),
                            cfg.start_timeout_s, frames_in);
          code = 4;
          break;
        }
        if (!samples.empty() && sink && t_last >= t_next) t_next = t_last + 0.999 * period_s, send(t_last, Eigen::VectorXd::Zero(wheels));
        continue;
      }
      const fusion::PoseBelief& est = live->estimator().estimate();
      const controller::PoseEstimate pe{est.t_s, est.x_world, Eigen::Vector3d::Zero(), est.covariance};
      const double t_now = t_last + seconds(now - last_arrival);  // the encoder clock, extrapolated
      if (!driving) {
        if (!samples.empty()) gap_warned = false;
        else if (!gap_warned && seconds(now - last_arrival) > cfg.watchdog_s)
          gap_warned = true, spdlog::warn("no encoder sample from {} for {:.2f} s (last t {:.6f})", encoders->name(),
                                          seconds(now - last_arrival), t_last);
      } else if (!supervisor.update(t_now, &pe)) {
        if (supervisor.reason() == controller::StopReason::kStale)
          why = fmt::format("watchdog: no encoder sample from {} for {:.3f} s (limit {:.3f} s; last t {:.6f})",
                            encoders->name(), seconds(now - last_arrival), cfg.watchdog_s, t_last);
        else if (supervisor.reason() == controller::StopReason::kUncertain)
          why = fmt::format("watchdog: estimate too uncertain (position sigma {:.1f} mm, limit {:.1f} mm; {} camera poses)",
                            1e3 * controller::positionSigma(est.covariance), 1e3 * cfg.max_position_sigma_m, poses);
        else
          why = "watchdog: invalid estimate (non-finite pose or covariance)";
        code = 4;
        break;
      }
      if (cfg.duration_s > 0 && t_last - t_first > cfg.duration_s) {
        why = fmt::format("--duration {} s reached", cfg.duration_s);
        break;
      }
      if (!sink) {
        if (!samples.empty()) latency.add(seconds(Clock::now() - now));
        continue;
      }
      if (samples.empty() || t_last < t_next) continue;
      t_next = t_last + 0.999 * period_s;  // one command per period of 1 kHz samples despite jitter
      if (!path) {
        path = controller::pathFromSpec(cfg.control, est.x_world, limits);
        t_path0 = t_last;
        spdlog::info("driving {} from ({:.4f} m, {:.4f} m, {:.2f} deg): {:.1f} s, then {:.1f} s to settle", cfg.control,
                     est.x_world(0), est.x_world(1), est.x_world(2) * 180 / std::numbers::pi, path->duration_s(),
                     cfg.settle_s);
      }
      const double tp = t_last - t_path0;
      if (tp > path->duration_s() + cfg.settle_s) {
        why = "path done";
        break;
      }
      send(t_last, control.wheelRates(path->sample(tp), est.x_world));
      latency.add(seconds(Clock::now() - now));
      if (cfg.headless) printTumLine(est.t_s, est.x_world);
    }
    stopRobot(why);
  } catch (...) {
    stopRobot("error");
    throw;
  }
  if (recorder) {
    recorder->close();
    spdlog::info("recorded {} frames and {} encoder samples into {}", recorder->frames(), recorder->samples(),
                 recorder->dir().string());
  }
  if (code == 4) spdlog::error("stopped: {}", why);
  else spdlog::info("{}", why);
  spdlog::info("{} encoder samples over {:.1f} s (largest gap {:.1f} ms; {} late datagrams dropped, {} malformed lines "
               "skipped){}{}",
               samples_in, t_last - t_first, 1e3 * max_gap, encoders->late(), encoders->malformed(),
               cam ? fmt::format("; {} frames, {} camera poses", frames_in, poses) : "",
               latency.count() == 0 ? ""
                                    : fmt::format("; latency sample arrival -> {} over {} {}: mean {:.3f} ms, p99 {:.2f} "
                                                  "ms, max {:.2f} ms",
                                                  sink ? "command sent" : "estimate", latency.count(),
                                                  sink ? "commands" : "batches", latency.mean_ms(),
                                                  latency.quantile_ms(0.99), latency.max_ms()));
  if (path && live->estimator().valid()) {
    const Eigen::Vector3d e = controller::poseError(path->end(), live->estimator().estimate().x_world);
    spdlog::info("estimate at the stop vs the path's end{}: dx {:+.2f} mm, dy {:+.2f} mm ({:.2f} mm), dphi {:+.3f} deg",
                 why == "path done" ? "" : fmt::format(" (stopped {:.2f} s into the {:.2f} s path)", t_last - t_path0,
                                                       path->duration_s()),
                 1e3 * e(0), 1e3 * e(1), 1e3 * e.head<2>().norm(), e(2) * 180 / std::numbers::pi);
  }
  return code;
}

}  // namespace omniloc::live
