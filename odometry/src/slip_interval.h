// Private to odometry/: the slip test (slip.h) shared by detectSlip and fusedOdometry: its
// constants, the sliding-window statistic, and the interval trim + wheel identification.
#pragma once

#include <omniloc/odometry/slip.h>
#include <omniloc/odometry/slip_window.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace omniloc::odometry::detail {

// The window test of slip.h (slip_window.h's model) slid over decoded 4-wheel increments:
// S = sum of s_j over the window of W increments ending at k.
class WindowTest {
 public:
  // nv: unit null vector (nullVector); K >= 2 decoded samples; model: slipNoiseModel's.
  WindowTest(const DecodedEncoders& dec, const Eigen::VectorXd& nv, const SlipNoiseModel& model,
             const SlipOptions& opt)
      : d_(dec.dtheta.data()), ex_(dec.excluded.data()) {
    W = windowSamples(dec, opt.window_s, dt_med);
    model_ = SlipWindowModel(nv, model, slipThreshold(opt.false_alarms_per_hour, static_cast<double>(W) * dt_med));
    options = opt;
  }

  // Increments per window of window_s, from the median sample period (of at most ~4096 evenly
  // spread increments; K >= 2), returned in dt_med.
  static Eigen::Index windowSamples(const DecodedEncoders& dec, double window_s, double& dt_med) {
    const auto K = static_cast<Eigen::Index>(dec.size());
    std::vector<double> dts;
    const Eigen::Index stride = std::max<Eigen::Index>(1, (K - 1) / 4096);
    for (Eigen::Index k = 1; k < K; k += stride)
      dts.push_back(dec.t_s[static_cast<size_t>(k)] - dec.t_s[static_cast<size_t>(k - 1)]);
    std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
    dt_med = dts[dts.size() / 2];
    return std::max<Eigen::Index>(1, std::lround(window_s / dt_med));
  }

  // s_k (slip_window.h); 0 for a sample with an excluded wheel.
  double residual(Eigen::Index k) const { return ex_[k] ? 0.0 : model_.residual(d_ + 4 * k); }
  // Variance of the single increment j's residual (the model with W = 1).
  double variance(Eigen::Index j) const { return model_.windowVariance(d_ + 4 * j); }
  // The test on the single increment j.
  bool significant(Eigen::Index j) const {
    const double sj = residual(j);
    return model_.exceeds(sj, variance(j));
  }
  // Window sums: S and the wheel turns Theta_i over the window ending at the last pushed k.
  struct Sums {
    double S = 0, Th[4] = {0, 0, 0, 0};
  };
  // Adds increment k (called for k = 1, 2, ... in order) to `s` and tests the window ending
  // there. The increment leaving the window (k - W) is re-read, not buffered: a hot loop keeps
  // `s` and a copy of the test in registers.
  [[gnu::always_inline]] bool push(Sums& s, Eigen::Index k) const {
    const double* dk = d_ + 4 * k;
    const double sk = residual(k);
    const double sw = k > W ? residual(k - W) : 0.0;  // 0 before the window fills
    s.S += sk - sw;
    for (int i = 0; i < 4; ++i) s.Th[i] += dk[i];
    if (k > W) {
      const double* dw = d_ + 4 * (k - W);
      for (int i = 0; i < 4; ++i) s.Th[i] -= dw[i];
    }
    return model_.exceeds(s.S, model_.windowVariance(s.Th));
  }
  bool push(Eigen::Index k) { return push(sums, k); }
  const SlipWindowModel& model() const { return model_; }

  SlipOptions options;  // the end rule and the attribution (wheelPosterior)
  Eigen::Index W = 1; // window [samples]
  double dt_med = 0;  // median sample period [s]
  Sums sums;          // of the windows pushed so far

 private:
  SlipWindowModel model_;
  const double* d_;
  const uint32_t* ex_;
};

// Runs of flagged windows merged into groups when a run starts at most W after the previous
// one ended. Fed window by window; a group is complete once a window has passed after it
// without a new run (no later run can merge).
class RunGrouper {
 public:
  explicit RunGrouper(Eigen::Index W) : W_(W) {}
  // Window k (k = 1, 2, ...; at_end for the last); true when a group completed: first(), last().
  bool push(Eigen::Index k, bool flagged, bool at_end) {
    if (flagged && run_first_ < 0) run_first_ = k;
    if ((!flagged || at_end) && run_first_ >= 0) {
      const Eigen::Index last = flagged ? k : k - 1;
      if (g_first_ >= 0 && run_first_ - g_last_ <= W_) {
        g_last_ = last;
      } else {  // g_first_ < 0 here: a group is completed before a run could start beyond W
        g_first_ = run_first_;
        g_last_ = last;
      }
      run_first_ = -1;
    }
    if (run_first_ < 0 && g_first_ >= 0 && (k >= g_last_ + W_ || at_end)) return complete();
    return false;
  }
  bool idle() const { return run_first_ < 0 && g_first_ < 0; }  // no run or group open
  Eigen::Index first() const { return done_first_; }
  Eigen::Index last() const { return done_last_; }

 private:
  bool complete() {
    done_first_ = g_first_;
    done_last_ = g_last_;
    g_first_ = -1;
    return true;
  }
  Eigen::Index W_, run_first_ = -1, g_first_ = -1, g_last_ = -1, done_first_ = -1, done_last_ = -1;
};

// Trim of slip.h: both ends of the group's hull [k1 - W + 1, k2] moved inwards to the first /
// last increment significant alone (the hull if none is).
inline void trimEnds(const WindowTest& test, Eigen::Index k1, Eigen::Index k2, Eigen::Index& a, Eigen::Index& b) {
  const Eigen::Index a_lo = std::max<Eigen::Index>(1, k1 - test.W + 1);
  a = a_lo;
  b = k2;
  while (a < b && !test.significant(a)) ++a;
  while (b > a && !test.significant(b)) --b;
  if (a == b && !test.significant(a)) {
    a = a_lo;
    b = k2;
  }
}

// The end by the maximum-likelihood change point in the last flagged window [k2 - W + 1, k2]
// for "slip of one sign up to b, none after", constrained to b >= b_min (the trimmed end):
// b maximises A_b^2 / V_b, A_b = sigma * sum s_j and V_b = sum var(s_j) over
// j = k2 - W + 1 .. b (sigma: the sign of that window's sum), over b in [max(b_min, k2 - W + 1), k2].
inline Eigen::Index changePointEnd(const WindowTest& test, Eigen::Index k2, Eigen::Index b_min) {
  const Eigen::Index b_lo = std::max<Eigen::Index>(1, k2 - test.W + 1);
  double sum_w = 0;
  for (Eigen::Index j = b_lo; j <= k2; ++j) sum_w += test.residual(j);
  const double sgn = sum_w < 0 ? -1.0 : 1.0;
  double acc = 0, var = 0, top = -std::numeric_limits<double>::infinity();
  Eigen::Index b = std::max(b_min, b_lo);
  for (Eigen::Index j = b_lo; j <= k2; ++j) {
    acc += sgn * test.residual(j);
    var += test.variance(j);
    const double gain = acc > 0 ? acc * acc / var : 0.0;
    if (j >= b_min && gain > top) top = gain, b = j;
  }
  return b;
}

// B = round(attribution_bin_s / dt) increments, at least one: the attribution evidence's time
// step, so that it does not sharpen with the sample rate.
inline Eigen::Index evidenceBin(const WindowTest& test) {
  return std::max<Eigen::Index>(1, std::lround(test.options.attribution_bin_s / test.dt_med));
}

// Residual-shape and inertia evidence of slip.h over the interval's increments [a, b]
// (decoding-excluded samples too: a stuck counter is a skid's clearest sign), in bins
// (evidenceBin; the last may be shorter): j below is a bin, s_j and d_j its sums.
// Shape: the cumulative residual C_j = sum s over a..j against the loss model C = -k n_i R_i
// (R_i wheel i's rigid turn, T_i - C / n_i, since a; 0 <= k <= 1) and the burst model
// C = c (t_j - t_(a-1)). Inertia: per wheel i the correlation of its slip increments s_j / n_i
// with the change of its rigid turn d_j,i - s_j / n_i. Fills iv.loss_log_rss, iv.burst_log_rss,
// iv.residual_samples (M, the bins) and iv.inertia_corr.
inline void residualEvidence(const DecodedEncoders& dec, const WindowTest& test, Eigen::Index a, Eigen::Index b,
                             SlipInterval& iv) {
  const double* n = test.model().n;
  const double* d = dec.dtheta.data();
  const Eigen::Index B = evidenceBin(test);
  double C = 0, T[4] = {0, 0, 0, 0}, sCt = 0, stt = 0, sCC = 0, sCR[4] = {0, 0, 0, 0}, sRR[4] = {0, 0, 0, 0};
  double sx[4] = {0, 0, 0, 0}, xx[4] = {0, 0, 0, 0}, ss[4] = {0, 0, 0, 0}, R_prev[4] = {0, 0, 0, 0};
  const double t0 = dec.t_s[static_cast<size_t>(a - 1)];
  Eigen::Index bins = 0;
  for (Eigen::Index j0 = a; j0 <= b; j0 += B, ++bins) {
    const Eigen::Index j1 = std::min(b, j0 + B - 1);
    double r = 0, dj[4] = {0, 0, 0, 0};
    for (Eigen::Index j = j0; j <= j1; ++j) {
      r += test.model().residual(d + 4 * j);
      for (int i = 0; i < 4; ++i) dj[i] += d[4 * j + i];
    }
    C += r;
    for (int i = 0; i < 4; ++i) T[i] += dj[i];
    const double t = dec.t_s[static_cast<size_t>(j1)] - t0;
    sCt += C * t, stt += t * t, sCC += C * C;
    for (int i = 0; i < 4; ++i) {
      if (std::abs(n[i]) < 1e-9) continue;
      const double R = T[i] - C / n[i];
      sCR[i] += C * R, sRR[i] += R * R;
      const double si = r / n[i], Rj = dj[i] - si;
      if (j0 > a) {
        const double x = Rj - R_prev[i];
        sx[i] += si * x, xx[i] += x * x, ss[i] += si * si;
      }
      R_prev[i] = Rj;
    }
  }
  iv.residual_samples = static_cast<double>(bins);
  // No fit is better than quantisation: q^2/6 per bin (the model at rest; a bin's sum telescopes).
  const double kFloor = iv.residual_samples * test.model().noiseVariance(0.0);
  iv.burst_log_rss = std::log(std::max(sCC - (stt > 0 ? sCt * sCt / stt : 0.0), kFloor));
  iv.loss_log_rss.assign(4, std::numeric_limits<double>::infinity());
  iv.inertia_corr.assign(4, 0.0);
  for (int i = 0; i < 4; ++i) {
    if (std::abs(n[i]) < 1e-9) continue;
    const double k = sRR[i] > 0 ? std::clamp(-sCR[i] / (sRR[i] * n[i]), 0.0, 1.0) : 0.0, c = -k * n[i];
    iv.loss_log_rss[static_cast<size_t>(i)] = std::log(std::max(sCC - 2 * c * sCR[i] + c * c * sRR[i], kFloor));
    if (xx[i] > 0 && ss[i] > 0) iv.inertia_corr[static_cast<size_t>(i)] = sx[i] / std::sqrt(xx[i] * ss[i]);
  }
}

// Leave-one-out roughness of the wheel rates over increments [lo, hi] (slip.h), the rates taken
// over bins (evidenceBin; the last may be shorter): fills
// iv.wheel_log_likelihood, -(m/2) log R_i.
inline void roughness(const DecodedEncoders& dec, const WindowTest& test, Eigen::Index lo, Eigen::Index hi,
                      SlipInterval& iv) {
  const double* n = test.model().n;
  const double* d = dec.dtheta.data();
  const Eigen::Index B = evidenceBin(test);
  double R[4] = {0, 0, 0, 0};
  double prev_w[4] = {0, 0, 0, 0}, prev_sig = 0;
  int m = 0;
  for (Eigen::Index j0 = lo; j0 <= hi; j0 += B) {
    const Eigen::Index j1 = std::min(hi, j0 + B - 1);
    const double dt = dec.t_s[static_cast<size_t>(j1)] - dec.t_s[static_cast<size_t>(j0 - 1)];
    double w[4] = {0, 0, 0, 0}, sig = 0;
    for (Eigen::Index j = j0; j <= j1; ++j) {
      for (int i = 0; i < 4; ++i) w[i] += d[4 * j + i];
      sig += test.residual(j);
    }
    for (int i = 0; i < 4; ++i) w[i] /= dt;
    sig /= dt;
    if (j0 > lo) {
      double common = 0, dw[4];
      for (int i = 0; i < 4; ++i) {
        dw[i] = w[i] - prev_w[i];
        common += dw[i] * dw[i];
      }
      const double dsig = sig - prev_sig;
      for (int i = 0; i < 4; ++i) {
        const double r = dw[i] - dsig / n[i];
        R[i] += common - dw[i] * dw[i] + r * r;
      }
      ++m;
    }
    for (int i = 0; i < 4; ++i) prev_w[i] = w[i];
    prev_sig = sig;
  }
  iv.wheel_log_likelihood.assign(4, 0.0);
  for (int i = 0; i < 4; ++i)  // a tiny floor keeps log finite for noiseless rates
    iv.wheel_log_likelihood[static_cast<size_t>(i)] = std::abs(n[i]) < 1e-9 ? -std::numeric_limits<double>::infinity()
                                                                            : -0.5 * std::max(m, 1) * std::log(R[i] + 1e-300);
}

// A group of flagged windows [k1, k2] (K samples in all) as a slip interval: its ends placed
// by the rules of slip.h, its peak residual, and the slipping wheel by slip.h's posterior
// (roughness of the wheel rates over [a - W, b + W], residual shape over [a, b]).
inline SlipInterval makeSlipInterval(const DecodedEncoders& dec, const WindowTest& test, Eigen::Index K,
                                     Eigen::Index k1, Eigen::Index k2) {
  const Eigen::Index W = test.W;
  Eigen::Index a, b;  // a <= b
  trimEnds(test, k1, k2, a, b);
  if (test.options.change_point_end) b = changePointEnd(test, k2, b);
  SlipInterval iv;
  iv.first = static_cast<size_t>(a);
  iv.last = static_cast<size_t>(b);
  iv.t_start_s = dec.t_s[iv.first - 1];
  iv.t_end_s = dec.t_s[iv.last];
  for (Eigen::Index j = a; j <= b; ++j) iv.peak_rad = std::max(iv.peak_rad, std::abs(test.residual(j)));
  roughness(dec, test, std::max<Eigen::Index>(1, a - W), std::min<Eigen::Index>(K - 1, b + W), iv);
  residualEvidence(dec, test, a, b, iv);
  wheelPosterior(test.options, iv);  // slip.h
  return iv;
}

}  // namespace omniloc::odometry::detail
