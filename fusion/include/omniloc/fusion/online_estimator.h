#pragma once
// Online pose estimation: an EKF on SE(2) fed by wheel odometry and late camera poses.
//
// State x = (x, y, phi) of T_world_body [m, m, rad] with additive first-order covariance P (the
// convention of odometry.h). All times on the encoder clock (camera times already shifted by
// the camera_time_offset: t_encoder = t_camera + offset).
// Prediction with one encoder sample's least-squares body increment xi (constant twist over
// the sample, exact arc, integrator.h) and its covariance Q:
//   x' = x (+) exp(xi),  P' = A P A^T + B Q B^T,  A, B = composeArcJacobians(x, xi).
// A camera frame at t_c inside sample (t_k, t_k+1] splits the increment (constant twist, so
// exp(a xi) exp((1 - a) xi) = exp(xi), with Q split as a Q and (1 - a) Q) and is applied at t_c:
//   innovation y = (z_xy - x_xy, wrap(z_phi - phi)), S = P + R, K = P S^-1,
//   x += K y, P = (I - K) P (I - K)^T + K R K^T (Joseph form).
// Gate: y^T S^-1 y above the chi-square(3) quantile `gate_probability` -> rejected (counted).
// Late frames: the filter keeps the last `buffer_s` of encoder samples with the state after
// each; a frame older than the newest sample rolls back to the sample before it and re-applies
// the buffered odometry and every later frame, so the result equals the one where each frame
// arrived on time (after the encoder sample that brackets it). Frames newer than the newest
// sample wait for it. Frames older than the buffer are dropped (counted in tooLate()).
// Before the first camera frame (or initialize()) there is no estimate.

#include <omniloc/data/platform.h>
#include <omniloc/odometry/odometry.h>

#include <cstddef>
#include <deque>
#include <vector>

#include <Eigen/Core>

namespace omniloc::fusion {

// One encoder sample's body motion from the previous sample to t_s.
struct OdometryIncrement {
  double t_s = 0;                                        // encoder clock
  Eigen::Vector3d xi_body = Eigen::Vector3d::Zero();     // (dx, dy, dphi) [m, m, rad]
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // of xi_body
};

struct IncrementOptions {
  // Relative wheel radius uncertainty left after calibration (1 sigma), modelled as white per
  // increment: valid for calibrated radii (the systematic part then stays below the camera's
  // noise between frames); with uncalibrated radii raise it.
  double radius_sigma = 5e-4;
  // Inside a detected slip interval the quantisation and radius part of the increment
  // covariance is multiplied by this factor (and the leave-one-out spread Q_s added):
  // slipping samples are down-weighted.
  double slip_inflation = 100.0;
  // Slip intervals are widened by this much each side (slip.h places each end within one
  // detection window).
  double slip_margin_s = 0.1;
  // The leave-one-out spread is a bias held over the interval, not white noise: with m
  // increments in the widened interval, each gets m Q_s, so that their sum has the variance
  // m^2 Q_s of m equal errors. false: Q_s per increment (white).
  bool slip_systematic = true;
};

// Per-sample increments of a robust odometry result (increment k from sample k-1 to k, k >= 1;
// xi recovered from the odometry poses, so integrating them reproduces result.trajectory).
// Covariance: J_m^+ (q^2/6) J_m^+T + radius_sigma^2 G G^T (G = J_m^+ diag(dtheta), mask m of
// odometry.h); inside the widened slip intervals times slip_inflation, plus Q_s, the spread of
// the leave-one-out fits, wheel h weighted (p_h + 1/N) / 2 (times m, see slip_systematic). Throws std::invalid_argument if
// result has no decoded samples matching its trajectory.
std::vector<OdometryIncrement> odometryIncrements(const data::Platform& platform,
                                                  const odometry::OdometryResult& result,
                                                  const IncrementOptions& options = {});

// chi-square(dof) quantile at probability p (Wilson-Hilferty: 1.7 % high at dof 3, p = 0.999;
// within 0.5 % for dof >= 30).
double chiSquareQuantile(int dof, double p);

struct PoseBelief {
  double t_s = 0;
  Eigen::Vector3d x_world = Eigen::Vector3d::Zero();     // (x, y, phi)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

// The EKF steps above (also the plain EKF without delay handling).
void predict(PoseBelief& belief, const Eigen::Vector3d& xi_body, const Eigen::Matrix3d& Q, double t_s);
// false (belief unchanged) when the squared Mahalanobis distance exceeds gate_d2; d2 returned.
bool cameraUpdate(PoseBelief& belief, const Eigen::Vector3d& z_world, const Eigen::Matrix3d& R,
                  double gate_d2, double* d2 = nullptr);

struct OnlineOptions {
  double buffer_s = 0.5;             // encoder history kept for late frames
  double gate_probability = 0.999;   // chi-square(3) gate; 1 = no gate
  // After this many consecutive gated frames the filter is assumed lost (odometry error beyond
  // its covariance, e.g. an undetected slip): the next frame re-initialises it (counted in
  // resets()). 0 = never.
  int reset_after_rejections = 5;
};

class OnlineEstimator {
 public:
  // Throws std::invalid_argument unless buffer_s > 0 and gate_probability in (0, 1].
  explicit OnlineEstimator(const OnlineOptions& options = {});

  // Optional prior, acting as the first encoder sample (instead of waiting for the first
  // camera frame). Throws std::logic_error after addOdometry.
  void initialize(double t_s, const Eigen::Vector3d& x_world, const Eigen::Matrix3d& covariance);
  // Encoder sample at t_s with the body motion since the previous sample (ignored for the
  // first sample). Throws std::invalid_argument unless t_s increases and inputs are finite.
  void addOdometry(double t_s, const Eigen::Vector3d& xi_body, const Eigen::Matrix3d& covariance);
  // Camera pose captured at t_s (encoder clock), whenever it arrives. Throws
  // std::invalid_argument for non-finite input.
  void addCamera(double t_s, const Eigen::Vector3d& z_world, const Eigen::Matrix3d& covariance);

  bool valid() const { return !samples_.empty() && samples_.back().valid; }
  // Pose and covariance at the newest encoder sample (valid() must hold).
  const PoseBelief& estimate() const { return samples_.back().after; }
  // Buffered state after the encoder sample at exactly t_s (it includes the frames captured up
  // to t_s that have arrived); nullptr if not buffered or not yet valid.
  const PoseBelief* stateAt(double t_s) const;
  size_t rejected() const;               // frames rejected by the gate
  size_t tooLate() const { return too_late_; }
  size_t resets() const;
  size_t accepted() const;

 private:
  struct Sample {
    double t_s;
    Eigen::Vector3d xi;
    Eigen::Matrix3d Q;
    PoseBelief after;
    bool valid;
    int rejections = 0;  // consecutive gated frames up to this sample
  };
  struct Frame {
    double t_s;
    Eigen::Vector3d z;
    Eigen::Matrix3d R;
    int state;  // 0 pending, 1 accepted, -1 rejected, 2 re-initialised the filter
  };
  void replayFrom(size_t i);
  void trim();

  OnlineOptions options_;
  double gate_d2_;
  std::deque<Sample> samples_;
  std::deque<Frame> frames_;  // by time
  size_t too_late_ = 0, rejected_trimmed_ = 0, accepted_trimmed_ = 0, resets_trimmed_ = 0;
};

}  // namespace omniloc::fusion
