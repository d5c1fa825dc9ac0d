#pragma once
// Slip detection from the redundant wheel (N = 4 wheels, 3 body DOF).
//
// Residual (kinematics.h): e_k = dtheta_k - J J^+ dtheta_k = s_k n, with n the unit null
// vector of J^T (paper layout: n = [1,-1,1,-1]/2) and s_k = n . dtheta_k [rad].
// Noise model of the sum S over a window of W increments, S = n . (theta_k - theta_{k-W}):
// - quantisation: a decoded cumulative angle is off by u ~ U(-q/2, q/2) (q = rad per count),
//   so S carries n . (u_k - u_{k-W}), variance q^2/6 whatever W (errors telescope);
// - radius tolerance: wheel i's true radius r_i (1 + eps_i), eps_i ~ N(0, sigma_r^2), adds
//   -sum_i n_i eps_i Theta_i with Theta_i the wheel's turn over the window.
//   var(S) = q^2/6 + sigma_r^2 sum_i n_i^2 Theta_i^2.
// Test: z^2 = S^2 / var(S) ~ chi-square(1) without slip. The threshold z* makes the false
// alarm rate `false_alarms_per_hour`: alpha = rate * W dt / 3600 per window,
// alpha = P(|N(0,1)| > z*). A slip interval is a run of windows above z* (runs closer than
// one window merged), [k1, k2] its first and last flagged window ends. Trim: its start is the
// first increment of the hull [k1-W+1, k2] whose own residual exceeds z* sigma_j (same model with
// W = 1), its end the last such one (the hull if none is). The end then moves on to the
// maximum-likelihood change point b of "residual of one sign up to b, none after" inside the
// last flagged window (the window test has found slip there), b not before the trimmed end
// (an increment significant alone is slip): b maximises A_b^2 / V_b, A_b = sign(S_k2) sum s_j,
// V_b = sum var(s_j), j = k2-W+1..b. A decaying slip's tail then counts while the window still
// sees it. change_point_end = false keeps the trimmed end (single-increment rule only).
//
// Wheel identification (leave-one-out smoothness): a slipping wheel's rate jumps where the
// body's motion stays smooth. For each wheel i, the rigid motion fitted to the other three
// predicts wheel rates J xi^(-i) = omega - (sigma / n_i) e_i (sigma = s / dt); its roughness
// R_i = sum_k |Delta (J xi^(-i))_k|^2 over the interval plus one window each side. With
// Gaussian roughness of unknown variance the profile likelihood of "wheel i slipped" is
// R_i^(-m/2) (m differences), so with a uniform prior
//   confidence_i = R_i^(-m/2) / sum_j R_j^(-m/2);
// the named wheel has the largest; 1/N means the history cannot tell the wheels apart.

#include <omniloc/data/platform.h>
#include <omniloc/odometry/encoder_decoder.h>

#include <filesystem>
#include <vector>

#include <Eigen/Core>

namespace omniloc::odometry {

struct SlipOptions {
  bool enabled = true;
  double radius_tolerance = 0.01;     // sigma_r, 1-sigma relative radius uncertainty
  double window_s = 0.1;              // W dt
  double false_alarms_per_hour = 1.0; // sets z*
  // End by the constrained change point above (off: the single-increment trim). On the
  // simulator's calibration slips the ends are within 0.06 s of truth.json's detectable
  // intervals (trim alone: one 0.15 s early); docs/odometry-speed.md.
  bool change_point_end = true;
};

struct SlipInterval {
  double t_start_s = 0, t_end_s = 0;  // t of the sample before the first increment, of the last
  size_t first = 0, last = 0;         // decoded sample indices of the first and last increment
  int wheel = 0;                      // 0-based
  double peak_rad = 0;                // largest |e_k| in the interval
  double confidence = 0;              // probability of `wheel` (see above)
  std::vector<double> wheel_probability;  // per wheel, sums to 1
};

// Unit null vector of J^T (N = 4), sign fixed so that its largest component is positive.
Eigen::VectorXd nullVector(const Eigen::MatrixX3d& J_wheels_twist);

// z* for a window of `window_samples` increments of `dt_s` each.
double slipThreshold(double false_alarms_per_hour, double window_duration_s);

// Samples with an excluded wheel (decoding glitches) carry no residual. Throws
// std::invalid_argument unless the platform has 4 wheels.
std::vector<SlipInterval> detectSlip(const DecodedEncoders& decoded, const data::Platform& platform,
                                     const SlipOptions& options = {});

// slip.csv: header t_start,t_end,wheel,peak,confidence (wheel 1-based, peak [rad]).
void writeSlipCsv(const std::vector<SlipInterval>& slips, const std::filesystem::path& path);

}  // namespace omniloc::odometry
