#pragma once
// Robust wheel odometry: decoding with glitch rules (encoder_decoder.h), slip detection
// (slip.h), slip handling and first-order SE(2) covariance.
//
// Body increment per sample: xi = J_m^+ dtheta, the least-squares fit to the wheels not
// excluded (mask m: decoding glitches, and the slipping wheel inside a slip interval when
// exclude_slipping_wheel; with slip_refit = kPosteriorMean the interval's increments are
// sum_h p_h J_(m+h)^+ dtheta instead); with 3 of 4 wheels the fit is exact (still full rank). If the
// remaining wheels do not determine the motion, the previous twist is held (counted in
// held_samples). Poses follow composeArc (exact constant-twist arc), T_world_body(0) = I.
//
// Covariance (first order, pose relative to the first sample): state error (dp, eps), eps the
// relative radius errors (systematic, eps ~ N(0, sigma_r^2 I)) and white per-increment wheel
// noise w ~ N(0, q^2/6) (quantisation; conservative, the true errors telescope):
//   xi = J_m^+ diag(1 + eps) (dtheta + w),  G = J_m^+ diag(dtheta),
//   P' = A P A^T + A C (B G)^T + B G C^T A^T + sigma_r^2 B G (B G)^T + B (J_m^+ Q_w J_m^+T + Q_s) B^T,
//   C' = A C + sigma_r^2 B G,
// with A, B the composeArc Jacobians, C = cov(dp, eps). Inside a slip interval the wheel is
// uncertain, one hypothesis "wheel h slipped" for the whole interval: the pose error under it,
// e_h' = A e_h + B (xi^(-h) - xi) from e_h = 0 at the interval's start, and the reported
// covariance P + Q_s, Q_s = sum_h p_h e_h e_h^T (law of total variance over the interval's
// wheel probabilities), folded into P at the interval's end. Also about the plain fit of an
// interval below exclude_min_confidence (not with exclude_slipping_wheel off).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/slip.h>

#include <filesystem>
#include <functional>
#include <vector>

#include <Eigen/Core>

namespace omniloc::odometry {

struct OdometryOptions {
  DecodeOptions decode;
  SlipOptions slip;                   // slip.enabled = false: plain least squares
  bool exclude_slipping_wheel = true; // re-fit from the other wheels inside slip intervals
  // ... only for intervals whose wheel confidence reaches this (others: plain least squares,
  // the covariance still spread over the hypotheses). 0.7: the gate with the lowest mean error
  // on the kinematic generator's training seeds among those never worse than plain least
  // squares on the physics simulator's seeds 1-6 (docs/slip-real.md).
  double exclude_min_confidence = 0.7;
  // Which re-fit (slip_handling): the named wheel's leave-one-out fit, or the posterior mean
  // over the hypotheses "wheel h slipped", xi = sum_h p_h J_(-h)^+ dtheta. With one redundant
  // wheel plain least squares is the same mean with weights n_h^2 (the prior: 1/4 each on the
  // paper's layout), so the posterior mean moves from least squares (a history that cannot tell
  // the wheels apart) to the named wheel's fit (a sure one).
  enum class SlipRefit { kNamedWheel, kPosteriorMean };
  SlipRefit slip_refit = SlipRefit::kNamedWheel;
  bool covariance = true;
  // Optional: re-names the wheel (and probabilities) of the detected intervals before the slip
  // handling uses them, e.g. from the camera twist (replay/slip_camera.h).
  std::function<void(const DecodedEncoders&, std::vector<SlipInterval>&)> identify_slip_wheels;
};

struct OdometryResult {
  DecodedEncoders decoded;
  std::vector<SlipInterval> slips;
  SlipNoiseModel slip_noise;            // the model the slip test used (slip.h)
  data::Trajectory trajectory;          // one pose per decoded sample
  std::vector<Eigen::Matrix3d> covariance;  // per pose, (x, y, phi) [m, m, rad]; empty if off
  size_t held_samples = 0;
};

OdometryResult robustOdometry(const data::Platform& platform, const data::EncoderLog& log,
                              const OdometryOptions& options = {});
// The same into `result`, reusing its storage (repeated or online use).
void robustOdometry(const data::Platform& platform, const data::EncoderLog& log, const OdometryOptions& options,
                    OdometryResult& result);

// The same result in one streaming pass after decoding (4 wheels, slip test on): per sample the
// window statistic of detectSlip and the exact-arc step, the integration one window behind the
// test so that each slip interval (trim and wheel identification included) is known before its
// samples are integrated. Agrees with robustOdometry bit for bit (tests/odometry/test_fused_pass.cpp).
// An identify_slip_wheels hook runs after the pass when exclude_slipping_wheel is off (the wheel
// does not enter the integration); other wheel counts, slip test off, or a hook with
// exclude_slipping_wheel call robustOdometry.
void fusedOdometry(const data::Platform& platform, const data::EncoderLog& log, const OdometryOptions& options,
                   OdometryResult& result);

// odometry_cov.csv: header t,xx,xy,xphi,yy,yphi,phiphi (m^2, m rad, rad^2).
void writeCovarianceCsv(const data::Trajectory& trajectory, const std::vector<Eigen::Matrix3d>& covariance,
                        const std::filesystem::path& path);

// Rotates the x, y block of each covariance by yaw_rad (the pose frame rotated by anchorAt).
void rotateCovariance(std::vector<Eigen::Matrix3d>& covariance, double yaw_rad);

}  // namespace omniloc::odometry
