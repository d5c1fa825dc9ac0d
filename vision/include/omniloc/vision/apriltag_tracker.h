#pragma once
// AprilTag ceiling tracker: the platform's tag (platform.h: AprilTagMarker, libapriltag's
// tag36h11) detected in every frame, its pose from the four corners.
//
// Detection: libapriltag (Debian's 3.3) on the 8-bit gray frame (16-bit frames scaled by
// 1/256, BGR converted to gray); only the configured id counts, and only with hamming <=
// max_hamming and decision_margin >= min_decision_margin. libapriltag puts pixel centres at
// +0.5 (pixel c covers [c, c + 1]); its corners are shifted by -0.5 px into OpenCV's convention
// (pixel c centred at c, camera_render.h), then refined (refineTagCorners, refine_corners):
// libapriltag's corners carry a bias that depends on the tag's heading against the pixel grid
// (position rms 0.71 mm with the edges along it, 0.09-0.19 mm otherwise; refined 0.071-0.085 mm,
// AprilTag.RefinedCornersAtEveryHeading). Refined corners on rendered frames: bias < 0.005 px,
// 0.032 px rms per axis. cv::cornerSubPix (5x5 window) on libapriltag's corners made the pose
// worse (0.29 mm against 0.11 mm rms, and 11 % of the frames rejected): not used.
// Pose: each corner cast onto the marker plane (PlaneCamera at led_height), q_i with
// Cov(q_i) = J_q_px sigma^2 I J_q_px^T (sigma = corner_sigma_px), then the SE(2) fit of
// led_pose.h against AprilTagMarker::cornersBody: covariance H^-1 of (x, y, phi). A fit whose
// chi2 (with model_sigma_m added to every corner; 8 - 3 = 5 dof) exceeds the 99.99 % quantile
// is rejected (a wrong tag size or a misdetection).
// Modes: with a pose less than max_coast_s old, the tag is searched in a window around its last
// pixels, grown by the motion max_speed_mps / max_yaw_rate_radps allow since (TrackerOptions);
// the full frame otherwise or when the window does not hold it (TrackResult::full_search).

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>
#include <omniloc/vision/led_pose.h>
#include <omniloc/vision/tracker.h>

#include <array>
#include <memory>
#include <optional>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <mrpt/math/TPose2D.h>
#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

namespace omniloc::vision {

struct AprilTagDetection {
  int id = -1;
  int hamming = 0;
  double decision_margin = 0;
  std::array<Eigen::Vector2d, 4> corners_px;  // OpenCV pixel convention, cornersBody order
};

// Every tag36h11 detection of a frame (8/16-bit, 1 or 3 channels), corners in OpenCV's pixel
// convention. Holds one libapriltag detector (not thread-safe; one per thread).
class AprilTagDetector {
 public:
  explicit AprilTagDetector(const AprilTagOptions& options = {});
  ~AprilTagDetector();
  AprilTagDetector(const AprilTagDetector&) = delete;
  AprilTagDetector& operator=(const AprilTagDetector&) = delete;
  // window: the part of the frame searched (empty: all of it); corners in frame pixels.
  std::vector<AprilTagDetection> detect(const cv::Mat& frame, const cv::Rect& window = {});

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool refine_;
};

// Refines the four corners of a detection (OpenCV pixels of the 8-bit gray `gray`, cornersBody
// order) as the intersections of lines fitted to the black border's four outer edges, each
// edge point the centroid of the intensity differences along the edge's normal (+-3 px, less
// for cells under 5 px); points beyond 3 robust sigmas of the first line fit are dropped. False (corners unchanged) when an edge has too few points or a corner
// would move by more than 1.5 px.
bool refineTagCorners(const cv::Mat& gray, std::array<Eigen::Vector2d, 4>& corners_px);

class AprilTagTracker final : public PoseTracker {
 public:
  // Throws std::invalid_argument when the platform has no apriltag entry.
  AprilTagTracker(const data::CameraModel& camera, const data::Platform& platform, const TrackerOptions& options = {});

  TrackResult track(const cv::Mat& frame, double t_s) override;
  void reset() override { have_last_ = false, have_pose_ = false; }
  std::string_view marker() const override { return "apriltag"; }

  const PlaneCamera& camera() const { return camera_; }

 private:
  PlaneCamera camera_;
  data::AprilTagMarker tag_;
  Eigen::Matrix<double, 4, 2> corners_body_m_;
  AprilTagOptions options_;
  TrackerOptions limits_;  // max_speed_mps, max_yaw_rate_radps, max_coast_s of the window
  AprilTagDetector detector_;
  bool have_last_ = false, have_pose_ = false;
  double last_t_s_ = 0, last_pose_t_s_ = 0;
  mrpt::math::TPose2D last_pose_;

  cv::Rect window(const cv::Size& frame, double t_s) const;
  TrackResult fromDetections(const std::vector<AprilTagDetection>& found) const;
};

}  // namespace omniloc::vision
