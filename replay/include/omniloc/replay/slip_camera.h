#pragma once
// Naming the slipping wheel from the camera twist (4 wheels, issue 3).
//
// Over a detected slip interval widened by `margin_s` each side, [t_a, t_b] (encoder clock),
// the wheels turned by D (cumulative decoded angles, interpolated at t_a and t_b) and the camera
// saw the body move by xi = sum_k log(T_k^-1 T_k+1) over its poses in between (endpoints
// interpolated). Rigid rolling predicts D = J xi (J = J_wheels_twist), so the disagreement is
//   d = D - J xi = a e_h + J delta + w,
// with a the slip of wheel h (unknown, flat prior), delta ~ N(0, 2 R) the camera error of the two
// ends (R = diag(sigma_xy^2, sigma_xy^2, sigma_phi^2)) and w ~ N(0, diag(q^2/3 + sigma_r^2 D_i^2))
// encoder quantisation and radius uncertainty. With C = 2 J R J^T + diag(...), hypothesis h has
// the marginal likelihood (a integrated out)
//   L_h = (e_h^T C^-1 e_h)^(-1/2) exp(-chi2_h / 2),
//   chi2_h = d^T C^-1 d - (e_h^T C^-1 d)^2 / (e_h^T C^-1 e_h),
// and with a uniform prior P(h | camera) = L_h / sum_j L_j. The camera evidence is independent of
// the encoder time history (slip.h); with combine_with_history the two multiply
// (confidence_h = P_hist(h) L_h / sum_j P_hist(j) L_j), else confidence_h = P(h | camera).
// The named wheel is the most probable. Intervals whose ends have no camera pose within
// max_gap_s keep the history's wheel (counted in `without_camera`).

#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/slip.h>

#include <vector>

namespace omniloc::replay {

struct CameraSlipOptions {
  double sigma_xy_m = 3e-4;       // camera pose noise (1 sigma)
  double sigma_phi_rad = 3e-4;
  double radius_sigma = 0.01;     // relative wheel radius uncertainty
  double margin_s = 0.1;          // interval widened by this each side (slip.h: ends within one window)
  double max_gap_s = 0.1;         // a camera pose within this of t_a and of t_b is required
  // Multiply with the time-history probabilities. Off by default: those come from a profile
  // likelihood over many samples and are overconfident (measured: 0.995 on the wrong wheel of the
  // `calibration` scenario's third event, where the camera alone gives the right one 0.97+).
  bool combine_with_history = false;
};

struct CameraSlipStats {
  size_t identified = 0, without_camera = 0, changed = 0;  // changed: wheel differs from the history's
};

// Camera-only probabilities of each wheel over [t_a, t_b]; empty when the camera does not cover it.
std::vector<double> cameraWheelProbability(const odometry::DecodedEncoders& decoded, const data::Platform& platform,
                                           const data::Trajectory& camera, double t_a_s, double t_b_s,
                                           const CameraSlipOptions& options);

// Disagreement d = D - J xi (above) over the window_s before each camera pose that has one
// (encoder and camera poses covering it); for plots. Rows: t, then d per wheel [rad].
std::vector<Eigen::VectorXd> cameraDisagreement(const odometry::DecodedEncoders& decoded,
                                                const data::Platform& platform, const data::Trajectory& camera,
                                                double window_s, double max_gap_s = 0.1);

// Re-names the wheel of every interval (wheel, confidence, wheel_probability) as above.
CameraSlipStats identifySlipWheels(const odometry::DecodedEncoders& decoded, const data::Platform& platform,
                                   const data::Trajectory& camera, const CameraSlipOptions& options,
                                   std::vector<odometry::SlipInterval>& slips);

}  // namespace omniloc::replay
