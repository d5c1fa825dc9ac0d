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
// Wheel identification: a posterior over "wheel i slipped" from two kinds of evidence.
// - Smoothness (leave-one-out): a slipping wheel's rate jumps where the body's motion stays
//   smooth. For each wheel i, the rigid motion fitted to the other three predicts wheel rates
//   J xi^(-i) = omega - (sigma / n_i) e_i (sigma = s / dt); its roughness R_i = sum_k |Delta (J
//   xi^(-i))_k|^2 over the interval plus one window each side, the rates k over bins of
//   attribution_bin_s (10 ms). With Gaussian roughness of unknown variance the profile likelihood
//   is R_i^(-m/2) (m differences).
// - Residual shape, from two explicit slip models over the interval's M bins (attribution_bin_s),
//   with the cumulative residual C_j = sum s since the interval's start:
//   - loss (skid, creep): wheel i travels (1 - k) of its rigid turn R_i (T_i - C / n_i, the
//     turn the other three imply), 0 <= k <= 1, so C = -k n_i R_i: the sign and the time profile
//     of the residual follow that wheel's own motion;
//   - burst (spin): an extra rate of either sign, C = c t, the same for every wheel.
//   Each is fitted by least squares (k clamped to [0, 1]); the profile likelihood of unknown
//   variance is RSS^(-M/2).
// With a uniform prior over the wheels, the loss model's prior share pi (SlipOptions::loss_prior)
// and the temperatures tau, beta of SlipOptions:
//   p_i ∝ R_i^(-tau m/2) (pi RSS_loss,i^(-beta M/2) + (1 - pi) RSS_burst^(-beta M/2)).
// The burst term is the same for every wheel: where no wheel's loss fits, the smoothness alone
// names the wheel. The named wheel has the largest p_i; 1/N means the history cannot tell.
// On a straight run at constant speed every wheel's R_i grows linearly, like t: no model can tell
// the wheels apart by shape there, and none does.
// - Inertia (opt-in, SlipOptions::withInertia): a wheel that lost traction is not carried by
//   the floor, so it does not follow the body's acceleration and its slip opposes the change of
//   its rigid turn. c_i = corr(s_j / n_i, Delta R_j) over the interval's bins j of
//   attribution_bin_s (M of them; R_j = d_j,i - s_j / n_i), and p_i is multiplied by
//   rho 4 softmax(-gamma sqrt(M) c)_i + 1 - rho. On the physics simulator's traction losses it
//   names 74 of 83 held-out intervals right (smoothness alone: 62); on slips whose timing
//   ignores the body's motion (the kinematic benchmark) 50 of 72, 7 wrongly above 0.9, so it is
//   not the default (docs/slip-real.md). The residual-shape models' M is the bins too.

// Learned noise (SlipNoise::learned, slipNoiseModel): a real robot's residual is not the
// quantisation-plus-tolerance model above (eccentric and worn wheels, roller ripple, backlash:
// robust sd 0.003-0.005 rad per 0.1 s window on the OptiOdom omni4 runs, 2-5 times the model).
// Fitted on the recording itself, over disjoint windows of W increments:
//   S = sum_i (n_i Theta_i - b+_i R+_i - b-_i R-_i) + noise,
//   var(S) = q^2/6 + g(Q),  Q = sum_i n_i^2 Theta_i^2,
// R_i the wheel's turn that the rigid motion explains, summed over the increments j of the
// window, (I - n n^T) dtheta_j, split by sign into R+-_i (forwards, backwards): b+- the
// systematic residual per radian of rigid turn (radius errors: -n_i eps_i, per direction; only
// b modulo n is determined, as n . R = 0; prior b ~ N(0, 0.05^2): nominal radii off by up to
// ~10 %, as OptiOdom's are; it keeps directions that the path does not excite near 0; flagged
// time on the omni4 sessions moves by at most 0.3 points between 0.02 and 0.1), g the noise as a function
// of the wheel turns (speed): non-negative, non-decreasing, piecewise linear from g(0) = 0 (at
// rest nothing moves) over up to 8 bins of windows sorted by Q (robust_fit.h). Roller ripple and
// eccentricity are position-type errors: over a window they saturate with speed, which a
// radius-tolerance term (linear in Q) cannot follow. Robust to the slips it contains: iterated
// weighted least squares on the windows within 3.5 sigma, the variance corrected for that
// truncation. The quantisation model is its floor (g >= 0). The test then uses these S and
// var(S); a single increment's variance is g at its own (small) Q.

#include <omniloc/data/platform.h>
#include <omniloc/odometry/encoder_decoder.h>

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace omniloc::odometry {

enum class SlipNoise { nominal, learned, automatic };

struct SlipOptions {
  bool enabled = true;
  // nominal: quantisation + radius_tolerance. learned: slipNoiseModel (the model holds on real
  // robots: on the OptiOdom omni4 sessions it flags 1.2 % of driving time where nominal flags
  // 9.1 %). automatic (default): the nominal model while it holds on the recording, else the
  // learned one (slipNoiseModel: the nominal test's false-alarm rate that the learned model
  // predicts, against ten times the stated one). Learned everywhere is not the default: on the
  // simulator, where the nominal model holds, it is more sensitive and finds slips whose wheel
  // the history names no better than chance (docs/slip-real.md).
  SlipNoise noise = SlipNoise::automatic;
  double radius_tolerance = 0.01;     // sigma_r, 1-sigma relative radius uncertainty
  double window_s = 0.1;              // W dt
  double false_alarms_per_hour = 1.0; // sets z*
  // End by the constrained change point above (off: the single-increment trim). On the
  // simulator's calibration slips the ends are within 0.06 s of truth.json's detectable
  // intervals (trim alone: one 0.15 s early); docs/odometry-speed.md.
  bool change_point_end = true;
  // The wheel posterior (above). The plain likelihoods (tau = beta = 1) are over-confident: the
  // m roughness terms are differences of rates, not independent, and the models are
  // approximations. The default is smoothness alone (beta = 0), tau = 0.39: it minimises the
  // negative log-likelihood of the true wheel over 987 detected events in 280 simulated logs
  // (test_slip_attribution.cpp, seeds 120-399; 5-fold choices 0.37-0.41); on the held-out
  // seeds 100-119 ECE 0.026 with no wrong wheel above 0.9 (tau = 1: 0.059, two).
  // withSlipModels() adds the residual-shape models, fitted the same way. On that generator
  // they halve the NLL. On the physics simulator's slips they name the wrong wheel more often,
  // so they are not the default (docs/slip-real.md).
  double attribution_temperature = 0.39;  // tau
  double shape_temperature = 0.0;         // beta; 0: smoothness alone
  double loss_prior = 0.97;               // pi, in (0, 1)
  // The attribution evidence (smoothness rates, residual shape, inertia) over bins of this
  // length [s], at least one increment each: at finer sample rates the rate differences are
  // quantisation noise and M grows, so the posterior would sharpen with the rate. 0.01 s: the
  // kinematic logs tau was fitted on (SlipAttribution.SampleRateDoesNotSharpenThePosterior).
  double attribution_bin_s = 0.01;
  double inertia_weight = 0.0;            // gamma (inertia, above); 0: off
  double inertia_prior = 1.0;             // rho, in (0, 1]
  // The residual-shape models at the values their fit gives (SlipModelsFittedOnOtherSeedsAndHeldOut).
  static SlipOptions withSlipModels() {
    SlipOptions o;
    o.attribution_temperature = 0.72, o.shape_temperature = 0.05, o.loss_prior = 0.99;
    return o;
  }
  // The inertia evidence at the values its fit on the physics simulator gives
  // (SlipSim.InertiaEvidenceFittedOnOtherPhysicsSeeds): traction losses under servo control.
  static SlipOptions withInertia() {
    SlipOptions o;
    o.attribution_temperature = 0.1, o.inertia_weight = 6.0, o.inertia_prior = 0.9;
    return o;
  }
  // This option set with the attribution (tau, beta, pi, gamma, rho) of `e`, e.g. a preset above.
  SlipOptions withAttributionOf(const SlipOptions& e) const {
    SlipOptions o = *this;
    o.attribution_temperature = e.attribution_temperature, o.shape_temperature = e.shape_temperature;
    o.loss_prior = e.loss_prior, o.inertia_weight = e.inertia_weight, o.inertia_prior = e.inertia_prior;
    return o;
  }
};

struct SlipInterval {
  double t_start_s = 0, t_end_s = 0;  // t of the sample before the first increment, of the last
  size_t first = 0, last = 0;         // decoded sample indices of the first and last increment
  int wheel = 0;                      // 0-based
  double peak_rad = 0;                // largest |e_k| in the interval
  double confidence = 0;              // probability of `wheel` (see above)
  std::vector<double> wheel_probability;  // per wheel, sums to 1
  // The evidence (above), before the temperatures: per wheel -(m/2) log R_i (-inf: not in n)
  // and log RSS of the loss model (inf: not in n); log RSS of the burst model; M.
  std::vector<double> wheel_log_likelihood, loss_log_rss;
  double burst_log_rss = 0, residual_samples = 0;
  std::vector<double> inertia_corr;  // per wheel, corr(slip, change of its rigid turn) in [-1, 1]
};

// The noise model the test used: nominal (b = 0, s0 = 0, s1 = radius_tolerance) or learned.
struct SlipNoiseModel {
  SlipNoise kind = SlipNoise::nominal;
  double bias_forward[4] = {0, 0, 0, 0};   // b+_i [rad residual per rad of rigid turn forwards]
  double bias_backward[4] = {0, 0, 0, 0};  // b-_i
  double quantisation_var = 0;             // q^2/6 [rad^2]
  double speed_var = 0;                    // nominal: radius_tolerance^2; learned: 0
  // Learned: g(Q), the variance above quantisation at Q = sum_i n_i^2 Theta_i^2 [rad^2],
  // piecewise linear between the knots (at most 8), flat beyond them.
  std::vector<double> knot_q, knot_var;
  size_t windows = 0, outliers = 0;        // windows fitted, of them beyond 3.5 sigma
  // automatic: the nominal test's false-alarm rate over the driving windows, as the learned model
  // predicts it, over the stated rate (0: not asked).
  double nominal_alarm_ratio = 0;
  std::string note;                        // why a learned model fell back to nominal; auto's choice
};

// Unit null vector of J^T (N = 4), sign fixed so that its largest component is positive.
Eigen::VectorXd nullVector(const Eigen::MatrixX3d& J_wheels_twist);

// alpha above: the stated false-alarm probability per window, min(1, rate * window / 3600).
double falseAlarmProbability(double false_alarms_per_hour, double window_duration_s);
// z* for a window of window_duration_s: P(|N(0,1)| > z*) = alpha.
double slipThreshold(double false_alarms_per_hour, double window_duration_s);

// Samples with an excluded wheel (decoding glitches) carry no residual. Throws
// std::invalid_argument unless the platform has 4 wheels.
std::vector<SlipInterval> detectSlip(const DecodedEncoders& decoded, const data::Platform& platform,
                                     const SlipOptions& options = {}, SlipNoiseModel* model = nullptr);

// The model of options.noise for `decoded` (learned: the fit above; nominal, or learned on
// fewer than 40 clean windows: the nominal model, with `note` saying why). automatic: the fit
// above, kept only where the nominal model does not hold: over the driving windows (a wheel
// turned by at least 5 counts) the nominal test's false-alarm probability under the learned
// model, P(|mu + N(0, v)| > z* sd_nominal) with mu its bias and v its variance, averaged, is more
// than ten times the stated rate (nominal_alarm_ratio > 10; `note` gives the figure).
SlipNoiseModel slipNoiseModel(const DecodedEncoders& decoded, const data::Platform& platform,
                              const SlipOptions& options = {});

// slipNoiseModel as a stream: disjoint windows of window_samples increments, fed one increment
// at a time (live sources); fit() gives slipNoiseModel's model for the increments added so far
// (options.noise learned or automatic; window_s: the windows' duration, for the threshold).
// max_windows > 0 keeps only the latest windows (between max_windows and 1.1 max_windows of
// them; the oldest are dropped in chunks): a refit reads every kept window, so a long stream
// needs a bound.
class SlipNoiseLearner {
 public:
  SlipNoiseLearner(const data::Platform& platform, const SlipOptions& options, long window_samples, double window_s,
                   size_t max_windows = 0);
  // One 4-wheel increment dtheta[0..3] [rad]; excluded: a decoding glitch (its window is left out).
  void add(const double* dtheta, bool excluded = false);
  SlipNoiseModel fit() const;
  size_t windows() const { return S_.size(); }  // complete clean windows so far

 private:
  SlipNoiseModel nominal_;
  SlipOptions options_;
  double n_[4] = {0, 0, 0, 0};
  long W_ = 1;
  double window_s_ = 0;
  size_t max_windows_ = 0;
  long in_window_ = 0;  // increments of the window being filled
  bool clean_ = true;
  double Th_[4] = {0, 0, 0, 0}, x_[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<double> S_, Q_, Th_max_, X_;  // per window; X_: 8 per window (Theta+_i, Theta-_i)
};

// One line for logs and reports: the kind, the sd at the knots, the bias.
std::string describe(const SlipNoiseModel& model);

// The posterior above from iv's evidence and options' tau, beta, pi: fills wheel_probability,
// wheel and confidence (detectSlip calls it; refitting the temperatures does too).
void wheelPosterior(const SlipOptions& options, SlipInterval& iv);

// slip.csv: header t_start,t_end,wheel,peak,confidence (wheel 1-based, peak [rad]).
void writeSlipCsv(const std::vector<SlipInterval>& slips, const std::filesystem::path& path);

}  // namespace omniloc::odometry
