#pragma once
// `omniloc live`: the tracking pipeline on live sources (docs/live.md).
//
// Per encoder sample: wheel increments dtheta = countDelta * radPerCount, body increment
// xi = J^+ dtheta (kinematics.h) with covariance var_q J^+ J^+T + radius_sigma^2 G G^T
// (G = J^+ diag(dtheta), as fusion::odometryIncrements) into the online EKF; the redundant-wheel
// residual e = dtheta - J J^+ dtheta (slip.h) summed per wheel over the last slip window and
// tested against slip.h's z* (var = q^2/6 + sigma_r^2 sum_i n_i^2 Theta_i^2); while above it the
// increments' covariance is multiplied by slip_inflation.
// Per frame: LedTracker -> camera pose (camera clock); with a pose, the EKF's camera update at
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

#include <atomic>
#include <cstdio>
#include <deque>
#include <filesystem>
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
  double slip_window_s = 0.1;
  double slip_radius_tolerance = 0.01;  // slip.h sigma_r
  double false_alarms_per_hour = 1.0;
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
  // Encoder samples in time order (EncoderLineParser guarantees increasing t).
  void addEncoder(const EncoderSample& sample);
  FrameResult addFrame(const cv::Mat& frame, double t_camera_s);

  const SlipState& slip() const { return slip_; }
  const fusion::OnlineEstimator& estimator() const { return estimator_; }
  const LiveOptions& options() const { return options_; }

 private:
  data::Platform platform_;
  LiveOptions options_;
  vision::LedTracker tracker_;
  fusion::OnlineEstimator estimator_;
  odometry::LeastSquaresKinematics kinematics_;
  odometry::TravelModel travel_;  // calib.yaml's wheel-travel terms, as decodeEncoders applies them
  std::optional<EncoderSample> last_;
  std::optional<odometry::SlipWindow> slip_window_;  // slip.h's test (4 wheels)
  SlipState slip_;
  size_t rejected_ = 0;
};

// A dataset folder (docs/dataset.md) written as it runs: platform.yaml and camera.yaml at open,
// then video.mkv (FFV1), frames.csv and encoders.csv appended and flushed line by line; close()
// (also the destructor) finalises the video. Throws data::InputError when the folder or video
// cannot be written, or when it already holds a dataset.
class Recorder {
 public:
  Recorder(const std::filesystem::path& dir, const data::Platform& platform, const data::CameraModel& camera,
           double fps);
  ~Recorder();
  void addFrame(const cv::Mat& frame, int64_t index, double t_camera_s);
  void addEncoder(const EncoderSample& sample);
  void close();
  size_t frames() const { return frames_; }
  size_t samples() const { return samples_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  data::CameraModel camera_;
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
  std::optional<double> radius_sigma;   // default: 5e-4 with --calib, else 3 x slip_radius_tolerance
  LiveOptions options;
};

// Runs until the camera stops, --duration, q/Esc, or *stop (set by the SIGINT handler).
// Exit code: 0 when frames were processed; 3 when the camera delivered no frame at all.
// Throws data::InputError for bad sources.
int runLive(const LiveConfig& config, const std::atomic<bool>& stop);

}  // namespace omniloc::live
