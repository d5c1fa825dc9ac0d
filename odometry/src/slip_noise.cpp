// The learned residual noise model of slip.h: robust fit over disjoint windows.
#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_window.h>

#include "robust_fit.h"
#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

namespace omniloc::odometry {

namespace {

constexpr double kClip = 3.5;       // windows beyond kClip sigma are left out of the fit
constexpr size_t kMinWindows = 40;  // fewer clean windows: the nominal model
constexpr double kBiasSd = 0.05;    // prior on b: nominal radii off by up to ~10 % (OptiOdom's: 12 %)
constexpr double kAutoRateFactor = 10;  // auto: the nominal model's real false-alarm rate may exceed the stated one this much

}  // namespace

SlipNoiseModel slipNoiseModel(const DecodedEncoders& dec, const data::Platform& platform, const SlipOptions& opt) {
  if (opt.noise == SlipNoise::nominal) return nominalSlipNoise(platform, opt.radius_tolerance);
  if (dec.dtheta.rows() != 4) throw std::invalid_argument("slip noise model: decoded increments are not for 4 wheels");
  const auto K = static_cast<Eigen::Index>(dec.size());
  if (K < 3) {
    SlipNoiseModel m = nominalSlipNoise(platform, opt.radius_tolerance);
    m.note = "too short to learn";
    return m;
  }
  double dt_med = 0;
  const Eigen::Index W = detail::WindowTest::windowSamples(dec, opt.window_s, dt_med);
  SlipNoiseLearner learner(platform, opt, static_cast<long>(W), static_cast<double>(W) * dt_med);
  for (Eigen::Index k = 1; k < K; ++k) learner.add(&dec.dtheta(0, k), dec.excluded[static_cast<size_t>(k)] != 0);
  return learner.fit();
}

SlipNoiseLearner::SlipNoiseLearner(const data::Platform& platform, const SlipOptions& options, long window_samples,
                                   double window_s, size_t max_windows)
    : nominal_(nominalSlipNoise(platform, options.radius_tolerance)),
      options_(options),
      W_(std::max(1L, window_samples)),
      window_s_(window_s),
      max_windows_(max_windows) {
  const Eigen::VectorXd nv = nullVector(data::wheelJacobian(platform.layout()));
  for (int i = 0; i < 4; ++i) n_[i] = nv(i);
}

void SlipNoiseLearner::add(const double* d, bool excluded) {
  clean_ = clean_ && !excluded;
  if (clean_) {
    double sj = 0;
    for (int i = 0; i < 4; ++i) sj += n_[i] * d[i];
    for (int i = 0; i < 4; ++i) {
      Th_[i] += d[i];
      const double r = d[i] - n_[i] * sj;  // rigid part (I - n n^T) dtheta
      x_[r > 0 ? i : 4 + i] += r;
    }
  }
  if (++in_window_ < W_) return;
  if (clean_) {
    double s = 0, qq = 0;
    for (int i = 0; i < 4; ++i) {
      s += n_[i] * Th_[i];
      qq += n_[i] * n_[i] * Th_[i] * Th_[i];
    }
    S_.push_back(s);
    Q_.push_back(qq);
    Th_max_.push_back(std::max({std::abs(Th_[0]), std::abs(Th_[1]), std::abs(Th_[2]), std::abs(Th_[3])}));
    X_.insert(X_.end(), x_, x_ + 8);
    if (max_windows_ > 0 && S_.size() > max_windows_ + max_windows_ / 10) {
      const auto drop = static_cast<long>(S_.size() - max_windows_);
      S_.erase(S_.begin(), S_.begin() + drop);
      Q_.erase(Q_.begin(), Q_.begin() + drop);
      Th_max_.erase(Th_max_.begin(), Th_max_.begin() + drop);
      X_.erase(X_.begin(), X_.begin() + 8 * drop);
    }
  }
  in_window_ = 0;
  clean_ = true;
  std::fill(Th_, Th_ + 4, 0.0);
  std::fill(x_, x_ + 8, 0.0);
}

SlipNoiseModel SlipNoiseLearner::fit() const {
  SlipNoiseModel m = nominal_;
  if (options_.noise == SlipNoise::nominal) return m;
  const bool automatic = options_.noise == SlipNoise::automatic;
  const auto nw = static_cast<Eigen::Index>(S_.size());
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>> Xm(X_.data(), nw, 8);
  const detail::RobustFit f = detail::robustFit(Xm, Eigen::Map<const Eigen::VectorXd>(S_.data(), nw),
                                                Eigen::Map<const Eigen::VectorXd>(Q_.data(), nw), m.quantisation_var,
                                                true, kBiasSd, kClip, kMinWindows);
  if (!f.ok) {
    m.note = fmt::format("{} clean windows ({} within {} sigma), fewer than {}: nominal model", nw,
                         nw - static_cast<Eigen::Index>(f.outliers), kClip, kMinWindows);
    return m;
  }
  if (automatic) {
    // Does the nominal model hold? Its test's false-alarm rate over the driving windows (a
    // wheel turned by at least 5 counts) as the learned model predicts it: per window
    // P(|mu + N(0, v)| > z* sd_nominal), mu the learned bias, v the learned variance; the
    // nominal model is kept unless that is more than kAutoRateFactor times the stated rate.
    const double q = std::sqrt(6.0 * m.quantisation_var);
    const double z = slipThreshold(options_.false_alarms_per_hour, window_s_);
    double rate = 0;
    size_t driving = 0;
    for (Eigen::Index j = 0; j < nw; ++j) {
      const auto u = static_cast<size_t>(j);
      if (Th_max_[u] < 5 * q) continue;
      const double mu = Xm.row(j).dot(f.beta), thr = z * std::sqrt(m.quantisation_var + m.speed_var * Q_[u]);
      const double sd = std::sqrt(2.0 * (m.quantisation_var + detail::excessVariance(f.knot_q, f.knot_var, Q_[u], true)));
      rate += 0.5 * (std::erfc((thr + mu) / sd) + std::erfc((thr - mu) / sd));
      ++driving;
    }
    const double stated = falseAlarmProbability(options_.false_alarms_per_hour, window_s_);
    m.nominal_alarm_ratio = driving ? rate / static_cast<double>(driving) / stated : 0.0;
    const std::string what = fmt::format(
        "auto: the nominal test would false-alarm at {:.3g} times the stated rate on the {} driving windows "
        "(as the learned model predicts; learned above {:g} times)",
        m.nominal_alarm_ratio, driving, kAutoRateFactor);
    if (!(m.nominal_alarm_ratio > kAutoRateFactor)) {
      m.note = what + ": nominal";
      return m;
    }
    m.note = what + ": learned";
  }
  m.kind = SlipNoise::learned;
  m.speed_var = 0;
  m.knot_q = f.knot_q;
  m.knot_var = f.knot_var;
  m.windows = static_cast<size_t>(nw);
  m.outliers = f.outliers;
  for (int i = 0; i < 4; ++i) {
    m.bias_forward[i] = f.beta(i);
    m.bias_backward[i] = f.beta(4 + i);
  }
  return m;
}

std::string describe(const SlipNoiseModel& m) {
  if (m.kind == SlipNoise::nominal)
    return fmt::format("nominal (quantisation {:.2g} rad + radius tolerance {:.3g}){}", std::sqrt(m.quantisation_var),
                       std::sqrt(m.speed_var), m.note.empty() ? "" : "; " + m.note);
  std::string sd;
  for (size_t j = 0; j < m.knot_q.size(); ++j)
    sd += fmt::format("{}{:.3g} at {:.3g}", j ? ", " : "", std::sqrt(m.quantisation_var + m.knot_var[j]),
                      std::sqrt(m.knot_q[j]));
  return fmt::format(
      "learned on {} windows ({} beyond {} sigma): sd [rad] {} (rad of turn, sqrt sum n_i^2 Theta_i^2); "
      "bias forward [{:.2g} {:.2g} {:.2g} {:.2g}] backward [{:.2g} {:.2g} {:.2g} {:.2g}] rad/rad; quantisation {:.2g} rad{}",
      m.windows, m.outliers, kClip, sd, m.bias_forward[0], m.bias_forward[1], m.bias_forward[2], m.bias_forward[3],
      m.bias_backward[0], m.bias_backward[1], m.bias_backward[2], m.bias_backward[3], std::sqrt(m.quantisation_var),
      m.note.empty() ? "" : "; " + m.note);
}

}  // namespace omniloc::odometry
