#pragma once
// Three-LED ceiling tracker: detection, identification by the scalene triangle, pose, track.
//
// Identification: candidates are cast onto the LED plane (PlaneCamera) and an assignment of
// candidates to LEDs 1..3 is accepted when the fitted pose explains them (chi2 of the fit,
// 2 n - 3 dof, below the 99.99 % quantile with pixel noise plus led_model_sigma_m); SE(2)
// excludes the mirrored triangle. A mirrored, permuted or partial triangle of distractors or
// reflections therefore fails on geometry; what passes must also be consistent with motion:
// with a track, the pose must lie within the bounds that max_speed / max_accel allow since the
// last pose (plus 5 sigma of both poses). Of several passing hypotheses that disagree, the one
// closest to the prediction wins if every rival is ambiguity_ratio times farther; else no pose.
// Modes: tracking (windows around the predicted LED pixels) when the track is fresh; full
// search otherwise or when tracking fails. Two LEDs give a pose only with a fresh track (their
// identities from continuity); fewer give none. A track older than max_coast_s is dropped and
// re-acquired by a full search with all three LEDs.
// Rolling shutter (camera.yaml's rolling_shutter_readout_s): each LED is placed at its row's
// time with the platform's rates from the track (led_pose.h); the pose is at the frame time.

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>
#include <omniloc/vision/detector.h>
#include <omniloc/vision/led_pose.h>

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <mrpt/math/TPose2D.h>
#include <opencv2/core/mat.hpp>

namespace omniloc::vision {

// AprilTagTracker (apriltag_tracker.h).
struct AprilTagOptions {
  // Corner pixel noise of the covariance (isotropic, independent): 0.025 px gives a mean NEES
  // near 3 for (x, y, phi) on rendered frames (AprilTag.PoseOnRenderedFramesAgainstTruth; the
  // refined corners scatter by 0.032 px per axis, partly as a common scale the SE(2) fit absorbs).
  double corner_sigma_px = 0.025;
  int max_hamming = 0;           // corrected bits allowed (tag36h11: codes 11 bits apart)
  double min_decision_margin = 40;  // weaker decodes are rejected (libapriltag's decision_margin)
  // libapriltag's quad_decimate: quads found at 1/2 resolution, corners refined at full (as
  // accurate as 1 on rendered frames, 4x faster: bench_vision BM_AprilTagTracker/1 and /2).
  double quad_decimate = 2.0;
  double model_sigma_m = 0.5e-3; // tag size / print / calibration error allowed by the chi2 gate
  bool refine_corners = true;    // refineTagCorners after libapriltag (apriltag_tracker.h)
};

struct TrackerOptions {
  DetectorOptions detector;
  AprilTagOptions apriltag;
  int window_half_px = 10;        // tracking window half size around a predicted LED (+ motion bound)
  int max_window_half_px = 40;    // larger predicted windows fall back to a full search
  double max_speed_mps = 2.0;     // platform limits, for the motion-consistency bounds
  double max_yaw_rate_radps = 8.0;
  double max_accel_mps2 = 5.0;
  double max_yaw_accel_radps2 = 30.0;
  double led_model_sigma_m = 0.5e-3;  // LED position / calibration error allowed by the gate
  double gate_sigmas = 5.0;           // pose-noise margin of the motion bounds
  double max_coast_s = 0.5;           // track age beyond which it is dropped
  double ambiguity_ratio = 4.0;       // a rival this many times farther from the prediction loses
  double flux_tolerance = 1.4;        // a spot whose flux (A s^2) changed by more than this factor
                                      // against the frame's common change is not that LED
  bool cramer_rao = false;            // compute TrackResult::pose_bound (~10 us a frame)
};

enum class TrackStatus {
  kThreeLeds,   // pose from all three LEDs
  kTwoLeds,     // pose from two LEDs and the track
  kAprilTag,    // pose from the four corners of the platform's AprilTag
  kNoPose,      // see TrackResult::reason
};

struct TrackResult {
  TrackStatus status = TrackStatus::kNoPose;
  bool has_pose() const { return status != TrackStatus::kNoPose; }
  mrpt::math::TPose2D T_world_body;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // (x, y, phi)
  std::array<bool, 3> led_used{false, false, false};
  std::array<Eigen::Vector2d, 3> led_px;  // centres of the used LEDs
  std::array<double, 3> led_flux{0, 0, 0};  // fitted amplitude * sigma^2 of the used LEDs
  std::array<Spot, 3> led_spot;           // the fitted spots of the used LEDs
  // Marker detections (AprilTag): the used tag's corners [px] in the order of
  // AprilTagMarker::cornersBody (empty for the LEDs), its id and decision margin.
  std::vector<Eigen::Vector2d> marker_corners_px;
  int marker_id = -1;
  double marker_decision_margin = 0;
  bool full_search = false;               // a full-frame search ran for this frame
  std::string reason;                     // why there is no pose
  // Cramér-Rao bound of (x, y, phi) from the fitted spots (cramer_rao.h: each used LED a
  // Gaussian of its fitted amplitude, sigma (less the pixel box, 1/12 px^2), background and
  // residual noise, clipped at the frame's full scale); with TrackerOptions::cramer_rao.
  std::optional<Eigen::Matrix3d> pose_bound;
};

// What a pose source from images provides, whatever the marker (pose_tracker.h).
class PoseTracker {
 public:
  virtual ~PoseTracker() = default;
  // Frames in time order (t_s strictly increasing; a gap = dropped frames).
  virtual TrackResult track(const cv::Mat& frame, double t_s) = 0;
  // Forget the track (the next frame is searched in full).
  virtual void reset() = 0;
  virtual std::string_view marker() const = 0;  // "leds", "apriltag"
};

class LedTracker final : public PoseTracker {
 public:
  // Throws std::invalid_argument when the platform has no led_positions.
  LedTracker(const data::CameraModel& camera, const data::Platform& platform,
             const TrackerOptions& options = {});

  // Frames in time order (t_s strictly increasing; a gap = dropped frames).
  TrackResult track(const cv::Mat& frame, double t_s) override;
  void reset() override { track_valid_ = false, have_velocity_ = false, have_flux_ = false; }
  std::string_view marker() const override { return "leds"; }

  const PlaneCamera& camera() const { return camera_; }

 private:
  struct Hypothesis;
  std::optional<Hypothesis> evaluate(const std::array<const Spot*, 3>& assignment, double t_s) const;
  double motionScore(const PoseFit& fit, double t_s) const;
  std::optional<TrackResult> trackWindows(const cv::Mat& frame, double t_s);
  std::optional<TrackResult> fullSearch(const cv::Mat& frame, double t_s, std::string& reason);
  std::optional<TrackResult> choose(std::vector<Hypothesis>& hyps, bool allow_two, std::string& reason) const;
  void update(const TrackResult& r, double t_s);
  mrpt::math::TPose2D predict(double t_s) const;
  std::optional<Eigen::Matrix3d> poseBoundOf(const TrackResult& r, double full_scale_dn) const;

  PlaneCamera camera_;
  Eigen::Matrix<double, 3, 2> leds_body_m_;
  TrackerOptions options_;
  bool track_valid_ = false, have_velocity_ = false;
  double last_t_s_ = 0, prev_dt_s_ = 0;
  mrpt::math::TPose2D last_pose_;
  Eigen::Matrix3d last_cov_ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();  // (vx, vy, omega), world frame
  bool have_flux_ = false;
  std::array<double, 3> flux_{0, 0, 0};  // smoothed spot flux of each LED (three-LED frames)
  double gain_ = 1;                      // last common flux change
};

}  // namespace omniloc::vision
