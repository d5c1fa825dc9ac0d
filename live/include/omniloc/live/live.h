#pragma once
// `omniloc live`: the tracking pipeline on live sources (docs/live.md).
//
// Per encoder sample: wheel increments dtheta = countDelta * radPerCount, body increment
// xi = J^+ dtheta (kinematics.h) with covariance var_q J^+ J^+T + radius_sigma^2 G G^T
// (G = J^+ diag(dtheta), as fusion::odometryIncrements) into the online EKF; the redundant-wheel
// residual e = dtheta - J J^+ dtheta (slip.h) summed per wheel over the last slip window and
// tested against slip.h's z* (var = q^2/6 + sigma_r^2 sum_i n_i^2 Theta_i^2); while above it the
// increments' covariance is multiplied by slip_inflation.
// Per frame: the platform's PoseTracker (vision/pose_tracker.h) -> camera pose (camera clock); with a pose, the EKF's camera update at
// t_camera + time_offset (encoder clock) with R = fit covariance + diag(camera_sigma^2).
// Latency: from the frame's arrival (read() returned) to the pose out (tracker and EKF done).

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>
#include <omniloc/fusion/online_estimator.h>
#include <omniloc/live/sources.h>
#include <omniloc/odometry/kinematics.h>
#include <omniloc/odometry/slip_window.h>
#include <omniloc/odometry/travel_model.h>
#include <omniloc/vision/tracker.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core/mat.hpp>
#include <opencv2/videoio.hpp>

namespace omniloc::live {

struct LiveOptions {
  double time_offset_s = 0;             // t_encoder = t_camera + offset
  double camera_sigma_xy_m = 3e-4;      // floor of the camera pose noise in the EKF
  double camera_sigma_phi_rad = 3e-4;
  double radius_sigma = 5e-4;           // fusion::IncrementOptions::radius_sigma (runLive: 0.03 without --calib)
  double slip_inflation = 100.0;
  // The slip window's test (slip.h): its window_s, false_alarms_per_hour, radius_tolerance and
  // noise model. noise nominal; or automatic / learned, fitted on the stream so far
  // (odometry::SlipNoiseLearner) every slip_refit_s of encoder time from slip_learn_after_s on,
  // the nominal model until then. A slip early in a short stream would otherwise be learned as
  // bias (a 1.5 s spin in the first 10 s: a bias of 0.48 rad/rad). Attribution is not used live.
  odometry::SlipOptions slip;
  double slip_refit_s = 10.0, slip_learn_after_s = 30.0;
  double slip_learn_history_s = 3600.0;  // the learner keeps this much of the latest windows
  std::optional<odometry::SlipNoiseModel> fixed_slip_noise;  // a given model instead (no learning)
  double trail_s = 20.0;                // overlay trail length
  vision::TrackerOptions tracker;
  fusion::OnlineOptions online;
};

struct FrameResult {
  double t_camera_s = 0;
  vision::TrackResult track;
  bool fused_valid = false;
  fusion::PoseBelief fused;  // estimate at the newest encoder sample after this frame
};

struct SlipState {
  std::vector<double> residual_rad;  // per wheel, windowed sum of e_i
  std::vector<double> level;         // per wheel, |sum e_i| / (z* sigma(S) |n_i|): 1 = threshold
  double z = 0, z_threshold = 0;     // |S| / sigma(S) of the window and slip.h's z*
  bool slipping() const { return z > z_threshold; }
};

class LiveTracker {
 public:
  // Throws std::invalid_argument when the platform has no led_positions.
  LiveTracker(const data::Platform& platform, const data::CameraModel& camera, const LiveOptions& options = {});
  // Encoders only (no camera): the estimate starts from the prior (setPrior, default the origin
  // with zero covariance) at the first encoder sample and is dead reckoning from there.
  LiveTracker(const data::Platform& platform, const LiveOptions& options);
  // The pose at the first encoder sample; before it (throws std::logic_error after).
  void setPrior(const Eigen::Vector3d& x_world, const Eigen::Matrix3d& covariance);
  // Encoder samples in time order (EncoderLineParser guarantees increasing t).
  void addEncoder(const EncoderSample& sample);
  // Throws std::logic_error for a tracker made without a camera.
  FrameResult addFrame(const cv::Mat& frame, double t_camera_s);

  const SlipState& slip() const { return slip_; }
  const odometry::SlipNoiseModel& slipNoise() const { return slip_noise_; }  // the model in use
  const fusion::OnlineEstimator& estimator() const { return estimator_; }
  const LiveOptions& options() const { return options_; }

 private:
  // Both public constructors: a tracker (camera) or none (encoders only, prior at the origin).
  LiveTracker(const data::Platform& platform, const LiveOptions& options, std::unique_ptr<vision::PoseTracker> tracker);
  void learnSlipNoise(double t_s, double dt_s, const double* dtheta);

  data::Platform platform_;
  LiveOptions options_;
  std::unique_ptr<vision::PoseTracker> tracker_;  // none: encoders only
  std::optional<std::pair<Eigen::Vector3d, Eigen::Matrix3d>> prior_;
  fusion::OnlineEstimator estimator_;
  odometry::LeastSquaresKinematics kinematics_;
  odometry::TravelModel travel_;  // calib.yaml's wheel-travel terms, as decodeEncoders applies them
  std::optional<EncoderSample> last_;
  std::optional<odometry::SlipWindow> slip_window_;  // slip.h's test (4 wheels)
  odometry::SlipNoiseModel slip_noise_;
  std::optional<odometry::SlipNoiseLearner> learner_;  // options.slip.noise != nominal
  std::vector<double> first_dt_;                        // sample periods before the learner starts
  double next_refit_s_ = 0;
  SlipState slip_;
  size_t rejected_ = 0;
};

// A dataset folder (docs/dataset.md) written as it runs: platform.yaml and camera.yaml at open,
// then video.mkv (FFV1), frames.csv and encoders.csv appended and flushed line by line; close()
// (also the destructor) finalises the video. Without a camera: platform.yaml and encoders.csv
// only (an encoder-only dataset). Throws data::InputError when the folder or video cannot be
// written, or when it already holds a dataset.
class Recorder {
 public:
  Recorder(const std::filesystem::path& dir, const data::Platform& platform,
           const std::optional<data::CameraModel>& camera, double fps);
  ~Recorder();
  void addFrame(const cv::Mat& frame, int64_t index, double t_camera_s);
  void addEncoder(const EncoderSample& sample);
  void close();
  size_t frames() const { return frames_; }
  size_t samples() const { return samples_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  double fps_;
  int wheels_;
  cv::VideoWriter video_;
  std::FILE* frames_file_ = nullptr;
  std::FILE* encoders_file_ = nullptr;
  size_t frames_ = 0, samples_ = 0;
};

struct OverlayState {
  const FrameResult* result = nullptr;
  const SlipState* slip = nullptr;
  std::deque<Eigen::Vector2d> trail_world_m;  // fused (else camera) positions
  double latency_ms = 0, fps = 0;
  bool recording = false, paused = false;
  size_t frames = 0, malformed_lines = 0;
};
// The frame (BGR) with the LED candidates (detectSpots), identities, triangle, pose, trail,
// slip bars, latency and frame rate.
cv::Mat drawOverlay(const cv::Mat& frame, const data::Platform& platform, const data::CameraModel& camera,
                    const OverlayState& state);

struct LiveConfig {
  std::string camera = "sim:square";    // --camera
  std::string encoders = "sim";         // --encoders
  std::string platform_file, camera_file, calib_file;  // needed unless sim
  uint64_t seed = 1;
  double speed = 1.0;                   // sim / file playback speed (0 = unpaced)
  double duration_s = 0;                // camera-clock seconds after the first frame (0 = until the end)
  bool headless = false;
  std::string print = "camera";         // headless stdout: camera | fused
  std::string record_dir;               // --record
  std::string screenshot;               // overlay PNG written at the end
  int max_consecutive_bad = 10;
  std::string control;                  // --control SCENARIO: closed loop on the live estimate
  double control_gain_per_s = 5.0;
  std::optional<double> time_offset_s;  // default: calib / simulator / 0
  std::optional<double> radius_sigma;   // default: 5e-4 with --calib, else 3 x slip.radius_tolerance
  // Driving a robot (runRobotLoop): --commands sends wheel-rate set-points (commands.h) that
  // follow --control PATH (controller::pathFromSpec) on the live estimate.
  std::string commands;                 // --commands udp:HOST:PORT | serial:DEV[:BAUD] | file:PATH
  std::string command_log;              // --command-log: every command line sent, as sent
  double command_rate_hz = 100;         // at most this many commands a second (one per encoder batch)
  double watchdog_s = 0.2;              // no encoder sample (or a stale estimate) this long: stop
  double start_timeout_s = 5;           // wait for the first encoder sample (and camera pose)
  double settle_s = 1.0;                // hold the end of the path this long, then stop and exit
  double max_speed_mps = 0.2, max_accel_mps2 = 0.5;  // path limits (controller::MotionLimits)
  double max_position_sigma_m = 0.01;   // fused feedback: stop above this position sigma
  std::array<double, 3> start_pose{0, 0, 0};  // --start-pose x [m], y [m], phi [deg] (encoders only)
  LiveOptions options;
};

// Runs until the camera stops, --duration, q/Esc, or *stop (set by the SIGINT handler).
// Exit code: 0 when frames were processed; 3 when the camera delivered no frame at all.
// Throws data::InputError for bad sources. --camera none or --commands: runRobotLoop.
int runLive(const LiveConfig& config, const std::atomic<bool>& stop);

// The encoder-driven loop (docs/live.md, "Driving a robot"): encoder samples into the online
// estimator as they arrive (the camera, when there is one, read on its own thread); with
// --commands one command per encoder batch (at most command_rate_hz) on the newest estimate,
// controller::WheelRateController on the path --control; headless, one TUM line per command
// (or per 1 / command_rate_hz of encoder time without commands).
// Stops the robot (all-zero commands, sent three times) and says why on: the path's end +
// settle_s (exit 0), *stop (exit 130), the watchdog (no encoder sample for watchdog_s, no first
// sample or camera pose within start_timeout_s, fused position sigma above the bound: exit 4),
// --duration (exit 0), a bad source mid-run (the error is re-thrown after the stop).
int runRobotLoop(const LiveConfig& config, const std::atomic<bool>& stop);

}  // namespace omniloc::live
