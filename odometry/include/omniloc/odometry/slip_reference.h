#pragma once
// Wheel slip as an external pose reference (motion capture) sees it, to check slip detection.
//
// In disjoint windows of window_s: each wheel's decoded turn Theta_i against the turn the
// reference's body motion implies, P = J log(T_a^-1 T_b) (integrator.h's logRelative; J of the
// platform, its calibrated radii if any). Per wheel a robust model of the difference
// d_i = Theta_i - P_i = c+_i P+_i + c-_i P-_i + e_i (radius error per direction; P+-: the
// implied turn when forwards / backwards), var(e_i) = q^2/6 + g_i(P_i^2) (reference noise and
// what grows with speed), fitted as slip.h's learned model is (robust_fit.h: windows within 3.5
// sigma, g piecewise linear and non-decreasing).
// A window shows a visible slip when some |e_i| / sigma_i exceeds `threshold_sigma`
// (e_i > 0: the wheel turned more than the body moved, a spin; < 0: a skid); such windows with
// at most one compared window between them (windows with a decoding glitch are not compared)
// are one event. Its deviation e (summed over its windows, variances summed) is then tested as
// one wheel's slip, e = s u_i (3 degrees of freedom left), against a body motion the encoders
// cannot see, e = J dxi (the platform slid as a whole, or the reference erred; 1 degree of
// freedom left, along n): `single_wheel` when the body is rejected (p < 0.01) and the wheel's
// chi-square p-value is the larger; the best wheel names the event. Only a single-wheel deviation has a component along n (n . e = n_i s), the
// one direction in which the encoders' redundancy sees anything; a body deviation has none.
// The reference clock may be offset from the encoders' (OptiOdom: 0.06-0.3 s from run to run):
// the offset is estimated first, as the shift within +-max_offset_s (in sample steps, refined
// by a parabola) that minimises the trimmed mean of d_i^2 (lowest 90 %).
//
// Scoring a detector against it: driving time is the windows in which some wheel turned by at
// least `moving_counts` encoder counts; flagged time is the detected intervals' total length;
// a single-wheel event is detected when a detected interval overlaps it, and the named wheel
// agrees when the interval overlapping it most names the event's wheel; body events are
// counted apart (and how many an interval overlaps).

#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/slip.h>

#include <vector>

namespace omniloc::odometry {

struct ReferenceSlipOptions {
  double window_s = 0.1;
  double threshold_sigma = 5.0;
  double max_offset_s = 0.5;
  double moving_counts = 5.0;
};

struct ReferenceSlipEvent {
  double t_start_s = 0, t_end_s = 0;  // encoder clock
  int wheel = 0;                      // 0-based, the best single-wheel hypothesis
  double z = 0;                       // e / sigma of that wheel (signed: > 0 spin, < 0 skid)
  double slip_rad = 0;                // e of that wheel, summed over the event
  double redundant_rad = 0;           // n . e
  double chi2_wheel = 0, chi2_body = 0;
  bool single_wheel = false;          // one wheel explains e better than a body motion
};

struct ReferenceSlip {
  double clock_offset_s = 0;  // reference time = encoder time + offset
  size_t windows = 0;         // compared
  size_t outlier_windows = 0; // of them, with a visible slip on some wheel
  double driving_s = 0;
  std::vector<double> floor_rad, top_rad;  // per wheel: sd at rest and at the highest speeds
  struct WheelModel {
    double scale_forward = 0, scale_backward = 0;  // c+, c-
    std::vector<double> knot_q, knot_var;          // g_i (robust_fit.h)
  };
  std::vector<WheelModel> wheel_models;
  double window_s = 0.1;
  std::vector<ReferenceSlipEvent> events;
};

// Throws std::invalid_argument when the reference does not overlap the encoders for at least
// 40 windows at any offset, or its fit fails.
ReferenceSlip referenceSlip(const DecodedEncoders& decoded, const data::Trajectory& reference,
                            const data::Platform& platform, const ReferenceSlipOptions& options = {});

struct SlipDetectionScore {
  double driving_s = 0, flagged_s = 0;
  size_t events = 0;                        // reference events
  size_t wheel_events = 0, detected = 0, named = 0, agreed = 0;  // single-wheel ones
  size_t body_events = 0, body_flagged = 0;  // body ones; of them overlapped by an interval
  // scoreAttribution: detected intervals the reference covers, attributes (p >= 0.9), agrees on.
  size_t intervals_covered = 0, intervals_attributable = 0, intervals_agreed = 0;
  double sum_p_named = 0;
};

SlipDetectionScore scoreSlipDetection(const ReferenceSlip& reference, const std::vector<SlipInterval>& detected);

// The reference's probability of each wheel for a detected interval: e over the interval (its
// first to last increment) under the per-wheel models, p(i) among "wheel i alone slipped"
// (uniform prior, slip amount free); empty when the reference or clean samples do not cover it.
std::vector<double> referenceWheelProbabilities(const ReferenceSlip& reference, const DecodedEncoders& decoded,
                                                const data::Trajectory& trajectory, const data::Platform& platform,
                                                const SlipInterval& interval);

// Adds to `score`: the detected intervals the reference covers, those it attributes with
// probability >= 0.9 and, of them, those where it names the detector's wheel; the sum of its
// probability of the detector's wheel.
void scoreAttribution(const ReferenceSlip& reference, const DecodedEncoders& decoded, const data::Trajectory& trajectory,
                      const data::Platform& platform, const std::vector<SlipInterval>& detected,
                      SlipDetectionScore& score);

// Sums of several runs' scores.
SlipDetectionScore& operator+=(SlipDetectionScore& a, const SlipDetectionScore& b);

}  // namespace omniloc::odometry
