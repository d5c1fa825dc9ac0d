// Private to odometry/: the end of the slip test shared by detectSlip and fusedOdometry.
#pragma once

#include <omniloc/odometry/slip.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace omniloc::odometry::detail {

// A flagged run of windows [k1, k2] (window length W samples, K samples in all) as a slip
// interval: trimmed to its significant samples (the hull if none stands out alone), its peak
// residual, and the slipping wheel by leave-one-out roughness of the wheel rates over
// [a - W, b + W]: p_i ∝ R_i^(-m/2). residual(k) is n . dtheta_k, significant(k) the per-sample test.
template <class Residual, class Significant>
SlipInterval makeSlipInterval(const DecodedEncoders& dec, const double n[4], Eigen::Index W, Eigen::Index K,
                              Eigen::Index k1, Eigen::Index k2, const Residual& residual,
                              const Significant& significant) {
  const double* d = dec.dtheta.data();
  Eigen::Index a = std::max<Eigen::Index>(1, k1 - W + 1), b = k2;
  const Eigen::Index a0 = a, b0 = b;
  while (a < b && !significant(a)) ++a;
  while (b > a && !significant(b)) --b;
  if (a == b && !significant(a)) {  // spread-out slip: keep the hull
    a = a0;
    b = b0;
  }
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
