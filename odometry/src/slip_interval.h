// Private to odometry/: the slip test (slip.h) shared by detectSlip and fusedOdometry: its
// constants, the sliding-window statistic, and the interval trim + wheel identification.
#pragma once

#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace omniloc::odometry::detail {

// The window test of slip.h on decoded 4-wheel increments: S = n . (theta_k - theta_{k-W}),
// var(S) = q^2/6 + sigma_r^2 sum_i n_i^2 Theta_i^2, flagged when S^2 > z*^2 var(S).
class WindowTest {
 public:
  // nv: unit null vector (nullVector); K >= 2 decoded samples.
  WindowTest(const DecodedEncoders& dec, const Eigen::VectorXd& nv, double rad_per_count, const SlipOptions& opt)
      : d_(dec.dtheta.data()), ex_(dec.excluded.data()) {
    for (int i = 0; i < 4; ++i) {
      n[i] = nv(i);
      n2_[i] = n[i] * n[i];
    }
    var_q_ = rad_per_count * rad_per_count / 6.0;
    sr2_ = opt.radius_tolerance * opt.radius_tolerance;
    // Median sample period, from at most ~4096 evenly spread increments.
    const auto K = static_cast<Eigen::Index>(dec.size());
    std::vector<double> dts;
    const Eigen::Index stride = std::max<Eigen::Index>(1, (K - 1) / 4096);
    for (Eigen::Index k = 1; k < K; k += stride)
      dts.push_back(dec.t_s[static_cast<size_t>(k)] - dec.t_s[static_cast<size_t>(k - 1)]);
    std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
    const double dt_med = dts[dts.size() / 2];
    W = std::max<Eigen::Index>(1, std::lround(opt.window_s / dt_med));
    const double z = slipThreshold(opt.false_alarms_per_hour, static_cast<double>(W) * dt_med);
    z2_ = z * z;
    ring_.assign(static_cast<size_t>(W), 0.0);
    slot_ = static_cast<size_t>(1 % W);
  }

  // n . dtheta_k; 0 for a sample with an excluded wheel.
  double residual(Eigen::Index k) const {
    const double* dk = d_ + 4 * k;
    return ex_[k] ? 0.0 : n[0] * dk[0] + n[1] * dk[1] + n[2] * dk[2] + n[3] * dk[3];
  }
  // Adds increment k (called for k = 1, 2, ... in order) and tests the window ending there.
  [[gnu::always_inline]] bool push(Eigen::Index k) {
    const double* dk = d_ + 4 * k;
    const double sk = residual(k);
    double& slot = ring_[slot_];  // residual of k - W (0 before the window fills)
    if (++slot_ == static_cast<size_t>(W)) slot_ = 0;
    S_ += sk - slot;
    slot = sk;
    for (int i = 0; i < 4; ++i) Th_[i] += dk[i];
    if (k > W) {
      const double* dw = d_ + 4 * (k - W);
      for (int i = 0; i < 4; ++i) Th_[i] -= dw[i];
    }
    const double var = var_q_ + sr2_ * (n2_[0] * Th_[0] * Th_[0] + n2_[1] * Th_[1] * Th_[1] +
                                        n2_[2] * Th_[2] * Th_[2] + n2_[3] * Th_[3] * Th_[3]);
    return S_ * S_ > z2_ * var;
  }

  double n[4];        // null vector
  Eigen::Index W = 1; // window [samples]

 private:
  const double* d_;
  const uint32_t* ex_;
  double n2_[4], var_q_, sr2_, z2_;
  std::vector<double> ring_;
  size_t slot_ = 0;  // k mod W for the next k, without a division per sample
  double S_ = 0, Th_[4] = {0, 0, 0, 0};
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

// A group of flagged windows [k1, k2] (K samples in all) as a slip interval: its ends placed
// by the change-point rule of slip.h inside the first and last flagged windows, its peak
// residual, and the slipping wheel by leave-one-out roughness of the wheel rates over
// [a - W, b + W]: p_i ∝ R_i^(-m/2).
inline SlipInterval makeSlipInterval(const DecodedEncoders& dec, const WindowTest& test, Eigen::Index K,
                                     Eigen::Index k1, Eigen::Index k2) {
  const Eigen::Index W = test.W;
  const double* n = test.n;
  const double* d = dec.dtheta.data();
  auto residual = [&](Eigen::Index k) { return test.residual(k); };
  // Start: the a in the first flagged window [k1 - W + 1, k1] where the residual summed from a
  // to k1, signed like that window's sum, peaks (the latest a on ties).
  const Eigen::Index a_lo = std::max<Eigen::Index>(1, k1 - W + 1), b_lo = std::max<Eigen::Index>(1, k2 - W + 1);
  double sum_w = 0;
  for (Eigen::Index j = a_lo; j <= k1; ++j) sum_w += residual(j);
  const double sgn_a = sum_w < 0 ? -1.0 : 1.0;
  Eigen::Index a = k1;
  double acc = 0, top = -std::numeric_limits<double>::infinity();
  for (Eigen::Index j = k1; j >= a_lo; --j) {
    acc += sgn_a * residual(j);
    if (acc > top) top = acc, a = j;
  }
  // End: the b in the last flagged window [k2 - W + 1, k2] where the residual summed from the
  // window's start to b, signed like that window's sum, peaks (the earliest b on ties).
  sum_w = 0;
  for (Eigen::Index j = b_lo; j <= k2; ++j) sum_w += residual(j);
  const double sgn_b = sum_w < 0 ? -1.0 : 1.0;
  Eigen::Index b = k2;
  acc = 0;
  top = -std::numeric_limits<double>::infinity();
  for (Eigen::Index j = b_lo; j <= k2; ++j) {
    acc += sgn_b * residual(j);
    if (acc > top) top = acc, b = j;
  }
  if (b < a) std::swap(a, b);  // one short burst: both windows overlap
  SlipInterval iv;
  iv.first = static_cast<size_t>(a);
  iv.last = static_cast<size_t>(b);
  iv.t_start_s = dec.t_s[iv.first - 1];
  iv.t_end_s = dec.t_s[iv.last];
  for (Eigen::Index j = a; j <= b; ++j) iv.peak_rad = std::max(iv.peak_rad, std::abs(residual(j)));

  const Eigen::Index lo = std::max<Eigen::Index>(1, a - W), hi = std::min<Eigen::Index>(K - 1, b + W);
  double R[4] = {0, 0, 0, 0};
  double prev_w[4] = {0, 0, 0, 0}, prev_sig = 0;
  int m = 0;
  for (Eigen::Index j = lo; j <= hi; ++j) {
    const double dt = dec.t_s[static_cast<size_t>(j)] - dec.t_s[static_cast<size_t>(j - 1)];
    const double* dj = d + 4 * j;
    double w[4];
    for (int i = 0; i < 4; ++i) w[i] = dj[i] / dt;
    const double sig = residual(j) / dt;
    if (j > lo) {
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
  // In logs; a tiny floor keeps log finite for noiseless rates.
  double logp[4], best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    logp[i] = std::abs(n[i]) < 1e-9 ? -std::numeric_limits<double>::infinity()
                                     : -0.5 * std::max(m, 1) * std::log(R[i] + 1e-300);
    best = std::max(best, logp[i]);
  }
  double sum = 0;
  iv.wheel_probability.resize(4);
  for (int i = 0; i < 4; ++i) sum += (iv.wheel_probability[static_cast<size_t>(i)] = std::exp(logp[i] - best));
  for (int i = 0; i < 4; ++i) {
    iv.wheel_probability[static_cast<size_t>(i)] /= sum;
    if (iv.wheel_probability[static_cast<size_t>(i)] > iv.confidence) {
      iv.confidence = iv.wheel_probability[static_cast<size_t>(i)];
      iv.wheel = i;
    }
  }
  return iv;
}

}  // namespace omniloc::odometry::detail
