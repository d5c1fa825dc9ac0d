#pragma once
// Supervision of the pose feedback of the closed loop. The controller runs at its own rate on
// the latest pose estimate (fused vision + odometry; during camera dropouts the estimator's
// odometry prediction with growing covariance). Each step the supervisor checks the estimate:
// - watchdog: older than max_age_s (or none yet) -> stop (stale);
// - uncertainty: position sigma (sqrt of the largest eigenvalue of the xy covariance) above
//   max_position_sigma_m or heading sigma above max_heading_sigma_rad -> stop (uncertain);
// - non-finite values, a non-symmetric / negative covariance, or a time stamp ahead of the
//   controller clock by more than max_age_s -> stop (invalid).
// A stop latches until reset(): the platform then brakes on its wheel encoders alone
// (brakeTorques), which need no pose.

#include <Eigen/Core>
#include <string_view>

namespace omniloc::controller {

struct PoseEstimate {
  double t_s = 0.0;                                      // estimate time, controller clock
  Eigen::Vector3d x_world = Eigen::Vector3d::Zero();     // (x [m], y [m], phi [rad])
  Eigen::Vector3d xd_world = Eigen::Vector3d::Zero();    // (vx, vy, omega)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of x_world [m^2, rad^2]
};

struct SupervisorLimits {
  double max_age_s = 0.05;
  double max_position_sigma_m = 0.01;
  double max_heading_sigma_rad = 0.05;
};

// Position sigma of a pose covariance: sqrt of the largest eigenvalue of its xy block [m].
double positionSigma(const Eigen::Matrix3d& covariance);

enum class StopReason { kNone, kStale, kUncertain, kInvalid };
std::string_view stopReasonName(StopReason reason);

class FeedbackSupervisor {
 public:
  // Throws std::invalid_argument unless all limits are finite and > 0.
  explicit FeedbackSupervisor(const SupervisorLimits& limits);

  // true: the estimate may be used at t_now_s; false: stopped (see reason()). estimate may be
  // nullptr (nothing received yet).
  bool update(double t_now_s, const PoseEstimate* estimate);
  bool stopped() const { return reason_ != StopReason::kNone; }
  StopReason reason() const { return reason_; }
  double stopTime_s() const { return t_stop_s_; }
  void reset() { reason_ = StopReason::kNone; }

 private:
  SupervisorLimits limits_;
  StopReason reason_ = StopReason::kNone;
  double t_stop_s_ = 0.0;
};

// Wheel-level brake: tau_i = -damping * dtheta_i/dt, limited to |tau_i| <= torque_limit_Nm.
// Throws std::invalid_argument for non-finite rates or non-positive parameters.
Eigen::Vector4d brakeTorques(const Eigen::Vector4d& wheel_rate_radps, double damping_Nms,
                             double torque_limit_Nm);

}  // namespace omniloc::controller
