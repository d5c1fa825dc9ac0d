#pragma once
// Batch calibration of wheel odometry against a pose reference (camera track or motion
// capture), solved with Ceres.
//
// Parameters: per-wheel radius r_i [m], a scale s on the wheel positions (reported as
// half_base = s * platform.half_base), for mecanum layouts a scale rho on tan(roller angle)
// (rollers that carry less or more than their nominal share of lateral motion), and, per
// dataset, the reference clock offset dt [s] (t_encoder = t_reference + dt; the
// camera_time_offset of calib.yaml).
// Model: with wheel i's nominal geometry (position p_i, drive direction d_i, roller angle
// gamma_i), a_i = d_i + rho tan(gamma_i) d_i^perp and row i of J_wheels_twist is
// [a_i, s (p_i x a_i)] / r_i (the general wheel model of platform.h);
// each encoder sample's body increment is the least-squares xi = J^+ dtheta, integrated as an
// exact SE(2) arc (constant twist within a sample, so poses between samples interpolate).
// Residual, for consecutive reference poses a, b about `segment_s` apart:
//   e = [R_a^T (p_b - p_a) - t_odo(a->b); wrap(dphi_ref - dphi_odo)] / [sigma_xy; sigma_phi],
// with the odometry motion pre-integrated over the encoder samples between t_a + dt and
// t_b + dt. Segments that overlap an excluded (slip) interval are left out; a robust loss
// bounds the influence of slip that was not detected.
// Optional wheel-travel terms (platform.h, odometry/travel_model.h), each switched on by an
// option and held at zero, with a warning, where the recordings do not excite it: the
// reference point b in the wheel frame (lever arms (s p_i - b) x a_i), a reverse radius per
// wheel, and the motion terms (translation while rotating, rotation while translating, its x/y
// anisotropy), whose smoothed-motion features are computed from the odometry before each
// stage and held fixed within it.

#include <omniloc/data/calibration.h>
#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <string>
#include <vector>

namespace omniloc::fusion {

struct TimeInterval {
  double t_start_s = 0, t_end_s = 0;  // encoder clock
};

struct CalibrationRecording {
  std::string name;                    // for messages (dataset folder)
  const data::EncoderLog* encoders = nullptr;
  data::Trajectory reference;          // reference clock (encoder clock when dt is not estimated)
  bool estimate_time_offset = false;
  double initial_time_offset_s = 0.0;
  std::vector<TimeInterval> excluded;  // e.g. detected slip intervals
};

enum class Objective {
  kSegments,    // relative motion over segments (robust to slip, honest covariance)
  kTrajectory,  // dead-reckoning error of each recording from its first reference pose (and
                // from the first pose after each gap: excluded interval, hole in the reference)
};

struct CalibrationOptions {
  Objective objective = Objective::kSegments;
  double segment_s = 1.0;            // length of one relative-pose residual
  double stride_s = 0.0;             // start of one segment to the next; 0 = segment_s (no overlap);
                                     // kTrajectory compares poses segment_s apart
  double sigma_xy_m = 1e-3;          // prior noise of one segment (before the a-posteriori factor)
  double sigma_phi_rad = 2e-3;
  double heading_weight = 1.0;       // heading residuals relative to their noise; 0: positions only
                                     // (OptiOdom's objective)
  double robust_scale = 3.0;         // Cauchy loss scale in sigmas; 0 = plain least squares
  double max_time_offset_s = 0.5;    // search range of dt
  bool estimate_radii = true;
  bool estimate_half_base = true;
  bool estimate_roller_angle = true; // only where some roller angle is not 0
  bool estimate_reference_offset = false;  // b: the reference point in the wheel frame
  bool estimate_reverse_radii = false;     // one radius per wheel for negative rotation
  bool estimate_motion_terms = false;      // data::MotionTerms: translation while rotating, rotation while translating
  bool estimate_motion_anisotropy = false; // data::MotionTerms: x/y anisotropy of the latter
  data::MotionTerms motion_shape;          // omega0, speed0, tau of the motion terms
  // Gaussian priors around nominal, relative 1-sigma: they only matter where the recordings
  // hardly determine a parameter combination (e.g. radii vs roller angle on one kind of path).
  double prior_radius = 0.25, prior_half_base = 0.25, prior_roller_angle = 0.05;
  double prior_reference_offset_m = 0.05, prior_reverse = 0.05, prior_motion = 0.1;
  int max_iterations = 100;
  bool verbose = false;
};

struct CalibrationResult {
  data::Calibration calibration;          // radii, half base, sigmas; offset of recording 0
  std::vector<double> time_offsets_s;     // one per recording (0 when not estimated)
  std::vector<double> time_offset_sigmas_s;
  std::vector<std::string> warnings;      // unobservable parameters (held at nominal) etc.
  int segments = 0, segments_excluded = 0, iterations = 0;
  double rms_before = 0, rms_after = 0;   // normalised residual rms
  double sigma0 = 1;                      // a-posteriori standard deviation of unit weight
  bool converged = false;
};

// Throws std::invalid_argument for unusable input (no overlap between reference and encoders,
// fewer segments than parameters).
CalibrationResult calibrate(const data::Platform& platform,
                            const std::vector<CalibrationRecording>& recordings,
                            const CalibrationOptions& options);

std::string formatSummary(const data::Platform& platform, const CalibrationResult& result);

}  // namespace omniloc::fusion
