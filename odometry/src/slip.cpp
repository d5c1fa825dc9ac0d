#include <omniloc/odometry/slip.h>

#include "slip_interval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/SVD>
#include <fmt/format.h>
#include <fmt/os.h>

namespace omniloc::odometry {

Eigen::VectorXd nullVector(const Eigen::MatrixX3d& J) {
  if (J.rows() != 4) throw std::invalid_argument(fmt::format("slip detection needs 4 wheels, got {}", J.rows()));
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullU);
  Eigen::VectorXd n = svd.matrixU().col(3);
  Eigen::Index imax;
  n.cwiseAbs().maxCoeff(&imax);
  return n(imax) < 0 ? Eigen::VectorXd(-n) : n;
}

double falseAlarmProbability(double false_alarms_per_hour, double window_duration_s) {
  if (!(false_alarms_per_hour > 0) || !(window_duration_s > 0))
    throw std::invalid_argument("slip threshold: false-alarm rate and window must be positive");
  return std::min(1.0, false_alarms_per_hour * window_duration_s / 3600.0);
}

double slipThreshold(double false_alarms_per_hour, double window_duration_s) {
  const double alpha = falseAlarmProbability(false_alarms_per_hour, window_duration_s);
  double lo = 0.0, hi = 40.0;  // erfc(z / sqrt 2) = alpha, decreasing in z
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<SlipInterval> detectSlip(const DecodedEncoders& dec, const data::Platform& platform,
                                     const SlipOptions& opt, SlipNoiseModel* model) {
  std::vector<SlipInterval> out;
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const Eigen::VectorXd nv = nullVector(J);
  const Eigen::Index K = static_cast<Eigen::Index>(dec.size());
  if (!opt.enabled || K < 3) return out;
  if (dec.dtheta.rows() != 4) throw std::invalid_argument("detectSlip: decoded increments are not for 4 wheels");
  const SlipNoiseModel noise = slipNoiseModel(dec, platform, opt);
  if (model) *model = noise;
  detail::WindowTest test(dec, nv, noise, opt);
  detail::RunGrouper groups(test.W);
  for (Eigen::Index k = 1; k < K; ++k)
    if (groups.push(k, test.push(k), k == K - 1))
      out.push_back(detail::makeSlipInterval(dec, test, K, groups.first(), groups.last()));
  return out;
}

void wheelPosterior(const SlipOptions& o, SlipInterval& iv) {
  const auto& L = iv.wheel_log_likelihood;
  const double top_L = *std::max_element(L.begin(), L.end());
  const bool shape = o.shape_temperature > 0;
  const double half_m = 0.5 * o.shape_temperature * iv.residual_samples;
  const double burst = shape ? std::log1p(-o.loss_prior) - half_m * iv.burst_log_rss : 0.0;
  // log(rho 4 softmax(-gamma sqrt(M) c)_i + 1 - rho): a traction loss (rho) or a slip the
  // body's acceleration does not explain; 0 without the inertia evidence.
  double in[4] = {0, 0, 0, 0};
  if (o.inertia_weight != 0 && iv.inertia_corr.size() == 4) {
    double a[4], top = -std::numeric_limits<double>::infinity(), z = 0;
    for (int i = 0; i < 4; ++i) top = std::max(top, a[i] = -o.inertia_weight * std::sqrt(iv.residual_samples) * iv.inertia_corr[static_cast<size_t>(i)]);
    for (int i = 0; i < 4; ++i) z += std::exp(a[i] - top);
    for (int i = 0; i < 4; ++i) in[i] = std::log(o.inertia_prior * 4 * std::exp(a[i] - top) / z + 1 - o.inertia_prior);
  }
  double l[4], best = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    const auto u = static_cast<size_t>(i);
    l[i] = std::isfinite(L[u]) ? o.attribution_temperature * (L[u] - top_L) : -std::numeric_limits<double>::infinity();
    if (shape && std::isfinite(L[u])) {  // log(pi RSS_loss^(-beta M/2) + (1 - pi) RSS_burst^(-beta M/2))
      const double loss = std::log(o.loss_prior) - half_m * iv.loss_log_rss[u], top = std::max(loss, burst);
      l[i] += top + std::log(std::exp(loss - top) + std::exp(burst - top));
    }
    l[i] += in[i];
    best = std::max(best, l[i]);
  }
  double sum = 0;
  iv.wheel_probability.assign(4, 0.0);
  for (int i = 0; i < 4; ++i) sum += (iv.wheel_probability[static_cast<size_t>(i)] = std::exp(l[i] - best));
  iv.confidence = 0;
  iv.wheel = 0;
  for (int i = 0; i < 4; ++i) {
    const double p = iv.wheel_probability[static_cast<size_t>(i)] /= sum;
    if (p > iv.confidence) iv.confidence = p, iv.wheel = i;
  }
}

void writeSlipCsv(const std::vector<SlipInterval>& slips, const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("t_start,t_end,wheel,peak,confidence\n");
  for (const SlipInterval& s : slips)
    f.print("{:.6f},{:.6f},{},{:.9g},{:.4f}\n", s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad, s.confidence);
}

}  // namespace omniloc::odometry
