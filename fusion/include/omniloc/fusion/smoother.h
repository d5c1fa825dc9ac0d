#pragma once
// Batch smoothing of wheel odometry and camera poses into one trajectory at the encoder rate.
//
// Model: the EKF of online_estimator.h (SE(2) state (x, y, phi), odometry increments with
// their slip-aware covariance as the process, camera poses as direct observations of the pose
// at their capture time, splitting the encoder sample they fall in), run forward over the whole
// recording, then a Rauch-Tung-Striebel backward pass:
//   G_n = P_n|n A_n+1^T P_n+1|n^-1,
//   x_n|N = x_n|n + G_n (x_n+1|N - x_n+1|n),  P_n|N = P_n|n + G_n (P_n+1|N - P_n+1|n) G_n^T
// (heading differences wrapped), over every node (encoder samples and camera times); the
// encoder-sample nodes are returned. Why RTS and not a Ceres pose graph: with the noise of
// both sensors at the mm / mrad level the linearisation error of one forward pass is far below
// the noise, the cost is linear in the samples (no iterations), it shares the motion model and
// Jacobians with the online filter, and it yields the smoothed covariance directly. Camera
// outliers are rejected by the filter's chi-square gate (the robust part).
// Camera frames are expected on the encoder clock (t_encoder = t_camera + camera_time_offset).
// The output starts at the first encoder sample after the first accepted camera frame.

#include <omniloc/data/trajectory.h>
#include <omniloc/fusion/online_estimator.h>

#include <vector>

#include <Eigen/Core>

namespace omniloc::fusion {

struct SmootherOptions {
  double gate_probability = 0.999;  // chi-square(3) gate of camera frames; 1 = none
  // After this many consecutive gated frames the forward pass is assumed lost (odometry error
  // beyond its covariance): the covariance is inflated by reset_variance * I (a process-noise
  // jump, so the backward pass stays consistent) and the next frame applied ungated. 0 = never.
  int reset_after_rejections = 5;
  double reset_variance = 1.0;  // [m^2, m^2, rad^2]
};

struct SmootherResult {
  data::Trajectory fused;                    // encoder clock
  std::vector<Eigen::Matrix3d> covariance;   // per fused pose, (x, y, phi)
  std::vector<Eigen::Matrix3d> filtered_covariance;  // forward-pass covariance at the same poses
  data::Trajectory filtered;                 // forward (causal) pass at the same times
  size_t camera_used = 0, camera_rejected = 0, camera_outside = 0, resets = 0;
};

// camera: poses on the encoder clock; camera_covariance: one per camera pose, or a single
// matrix used for all. Throws std::invalid_argument for mismatched sizes, non-finite input,
// non-increasing times or when no camera frame falls inside the odometry's span.
SmootherResult smoothTrajectory(const std::vector<OdometryIncrement>& increments, double t_first_s,
                                const data::Trajectory& camera,
                                const std::vector<Eigen::Matrix3d>& camera_covariance,
                                const SmootherOptions& options = {});

}  // namespace omniloc::fusion
