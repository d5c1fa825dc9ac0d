#pragma once
// Closed-loop runs: the controller (omniloc::controller) drives the simulated plant (plant.h)
// at 1 kHz around a pose estimate instead of the scenario's open-loop wheel-angle servos.
//
// Per 1 kHz step (encoder clock t):
// - odometry: the motor encoder count increments (quantised, nominal platform) give the body
//   increment xi = J_nom^+ dtheta (least squares, Eq. (1) inverted), Q = J^+ diag(q^2/6 +
//   (2k + 1) (radius_sigma dtheta_i)^2) J^+T (q = one count in wheel radians; k = steps since
//   the newest delivered camera capture: K such increments sum to (radius_sigma K dtheta)^2, the
//   systematic radius error growing linearly with distance since the last fix);
// - camera (measurement model, or rendered + tracked: CameraMeasurement): a frame is captured every 1/fps
//   (frames.csv schedule of simulate()), dropped with the scenario's drop probability or
//   when an LED is occluded or inside a configured outage; a captured pose is the true pose
//   plus Gaussian noise (sigma_xy, sigma_phi: the tracker's measured error on rendered video)
//   and arrives latency_s after capture;
// - feedback estimate: truth (true pose and twist), odometry (dead reckoning from the start
//   pose), camera (the newest delivered pose extrapolated to now with the velocity between the
//   last two; its age, for the watchdog, is that of the capture), fused (fusion::OnlineEstimator: odometry every step, camera poses
//   applied at their capture time when they arrive);
// - controller::FeedbackSupervisor checks the estimate (watchdog on its age, uncertainty bound,
//   validity; odometry and truth are not bounded in uncertainty); a stop latches and the
//   wheels brake on their encoders (controller::brakeTorques);
// - control law: position (Eq. (3)-(4), controller::PositionController, the scenario's servo
//   gains, motor torques) or torque (Eq. (6) + allocation, controller::TorqueController; wheel
//   torques / gear ratio at the motors; loads from controller statics of the scenario's
//   nominal suspension, floor and centre of mass, with the load transfer of the acceleration
//   the last force command gives (a = f / m, at most mu g, low-passed over 20 ms; the centre of
//   mass shifted by -h a / g); the force command scaled down where it would
//   use more than max_utilisation of a wheel's predicted friction capacity; force_limit: the
//   force least-norm admits, shared by every allocation, or each allocation's own).

#include <omniloc/controller/allocation.h>
#include <omniloc/controller/feedback.h>
#include <omniloc/controller/torque_control.h>
#include <omniloc/sim/simulator.h>

#include <filesystem>
#include <string_view>
#include <vector>

namespace omniloc::sim {

enum class Feedback { kOdometry, kCamera, kFused, kTruth };
// "odometry", "camera", "fused", "truth"; throws std::invalid_argument otherwise.
Feedback parseFeedback(std::string_view name);
std::string_view feedbackName(Feedback feedback);

enum class ControlLaw { kPosition, kTorque };
// "position", "torque"; throws std::invalid_argument otherwise.
ControlLaw parseControlLaw(std::string_view name);

struct CameraMeasurement {
  // true: each frame is rendered (omniloc::render, the frames of writeVideo) once its exposure
  // has ended and tracked (vision::LedTracker); its pose and covariance are the tracker's and
  // the sigmas below are unused. false: the Gaussian measurement model.
  bool render_and_track = true;
  double sigma_xy_m = 3e-4;     // tracker error on rendered video (replay: 0.3 mm, 0.3 mrad)
  double sigma_phi_rad = 3e-4;
  double latency_s = 0.06;      // capture (exposure middle) to arrival, > half the exposure
  std::vector<Interval> outages;  // no frames captured in [t_start, t_end] (index unused)
};

struct ClosedLoopConfig {
  Feedback feedback = Feedback::kFused;
  ControlLaw law = ControlLaw::kPosition;
  controller::Allocation allocation = controller::Allocation::kLeastNorm;
  CameraMeasurement camera;
  double radius_sigma = 0.02;   // relative radius uncertainty of the nominal odometry (uncalibrated)
  controller::SupervisorLimits limits{0.15, 0.01, 0.05};  // age [s], sigma_xy [m], sigma_phi [rad]
  std::vector<Interval> encoder_outages;  // encoder data withheld from the estimator (watchdog tests)
  double brake_damping_Nms = 0.02;        // motor side, after a stop
  // Torque law: traction limit on the predicted peak friction utilisation (static loads, the
  // scenario's mu_static; controller::TorqueControlConfig::max_utilisation); 0 = off.
  double max_utilisation = 0.9;
  controller::ForceLimit force_limit = controller::ForceLimit::kShared;  // whose force the limit admits
};

// One row of control.csv per encoder sample (the last row: the run's end, last estimate and command).
struct ControlSample {
  double t_s;
  Eigen::Vector3d x_ref, x_est, x_true;
  Eigen::Vector4d motor_torque_Nm;      // commanded (before the motor limits)
  bool stopped;
};

struct ClosedLoopResult {
  size_t camera_poses = 0;              // pose measurements delivered to the estimator
  size_t tracker_failures = 0;          // render_and_track: delivered frames without a pose
  SimResult sim;                        // frames / dropped_frames: the camera schedule used
  std::vector<ControlSample> control;
  controller::StopReason stop = controller::StopReason::kNone;
  double t_stop_s = 0.0;
  double slip_time_s = 0.0;             // time with at least one wheel slipping
  double peak_utilisation = 0.0;        // max over steps and wheels of |traction| / (mu_static N)
  double peak_planned_utilisation = 0.0;  // torque law: max of the controller's |tau_i| / (r mu N_i)
  double rms_tracking_error_m = 0.0;    // position, reference - truth, over every step
  double max_tracking_error_m = 0.0;
  Eigen::Vector3d final_error = Eigen::Vector3d::Zero();  // reference end - true final pose
};

// Throws std::invalid_argument for an allocation other than least-norm with the position law.
ClosedLoopResult runClosedLoop(const ScenarioConfig& scenario, const ClosedLoopConfig& config);

// control.csv: t_s, ref x y phi, est x y phi, true x y phi, tau1..4 [N m motor], stopped.
void writeControlCsv(const ClosedLoopResult& result, const std::filesystem::path& path);

}  // namespace omniloc::sim
