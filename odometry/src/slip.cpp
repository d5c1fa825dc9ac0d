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

double slipThreshold(double false_alarms_per_hour, double window_duration_s) {
  if (!(false_alarms_per_hour > 0) || !(window_duration_s > 0))
    throw std::invalid_argument("slip threshold: false-alarm rate and window must be positive");
  const double alpha = std::min(1.0, false_alarms_per_hour * window_duration_s / 3600.0);
  double lo = 0.0, hi = 40.0;  // erfc(z / sqrt 2) = alpha, decreasing in z
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::vector<SlipInterval> detectSlip(const DecodedEncoders& dec, const data::Platform& platform,
                                     const SlipOptions& opt) {
  std::vector<SlipInterval> out;
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const Eigen::VectorXd nv = nullVector(J);
  const Eigen::Index K = static_cast<Eigen::Index>(dec.size());
  if (!opt.enabled || K < 3) return out;
  if (dec.dtheta.rows() != 4) throw std::invalid_argument("detectSlip: decoded increments are not for 4 wheels");
  const double n[4] = {nv(0), nv(1), nv(2), nv(3)};
  const double n2[4] = {n[0] * n[0], n[1] * n[1], n[2] * n[2], n[3] * n[3]};
  const double q = platform.radPerCount();
  const double var_q = q * q / 6.0;
  const double sr2 = opt.radius_tolerance * opt.radius_tolerance;

  // Median sample period, from at most ~4096 evenly spread increments.
  std::vector<double> dts;
  const Eigen::Index stride = std::max<Eigen::Index>(1, (K - 1) / 4096);
  for (Eigen::Index k = 1; k < K; k += stride)
    dts.push_back(dec.t_s[static_cast<size_t>(k)] - dec.t_s[static_cast<size_t>(k - 1)]);
  std::nth_element(dts.begin(), dts.begin() + static_cast<long>(dts.size() / 2), dts.end());
  const double dt_med = dts[dts.size() / 2];
  const Eigen::Index W = std::max<Eigen::Index>(1, std::lround(opt.window_s / dt_med));
  const double z = slipThreshold(opt.false_alarms_per_hour, static_cast<double>(W) * dt_med);
  const double z2 = z * z;

  const double* d = dec.dtheta.data();  // column-major, 4 per sample
  const uint32_t* ex = dec.excluded.data();
  auto residual = [&](Eigen::Index k) {
    const double* dk = d + 4 * k;
    return ex[k] ? 0.0 : n[0] * dk[0] + n[1] * dk[1] + n[2] * dk[2] + n[3] * dk[3];
  };

  // Window test; runs of flagged windows, merged when closer than a window.
  std::vector<std::pair<Eigen::Index, Eigen::Index>> runs;
  double S = 0, Th[4] = {0, 0, 0, 0};
  Eigen::Index run_first = -1;
  std::vector<double> ring(static_cast<size_t>(W), 0.0);  // residuals of the window
  for (Eigen::Index k = 1; k < K; ++k) {
    const double* dk = d + 4 * k;
    const double sk = residual(k);
    double& slot = ring[static_cast<size_t>(k % W)];
    S += sk - slot;  // slot holds the residual of k - W (0 before the window fills)
    slot = sk;
    for (int i = 0; i < 4; ++i) Th[i] += dk[i];
    if (k > W) {
      const double* dw = d + 4 * (k - W);
      for (int i = 0; i < 4; ++i) Th[i] -= dw[i];
    }
    const double var = var_q + sr2 * (n2[0] * Th[0] * Th[0] + n2[1] * Th[1] * Th[1] + n2[2] * Th[2] * Th[2] + n2[3] * Th[3] * Th[3]);
    const bool flagged = S * S > z2 * var;
    if (flagged && run_first < 0) run_first = k;
    if ((!flagged || k == K - 1) && run_first >= 0) {
      const Eigen::Index last = flagged ? k : k - 1;
      if (!runs.empty() && run_first - runs.back().second <= W) runs.back().second = last;
      else runs.emplace_back(run_first, last);
      run_first = -1;
    }
  }

  auto sampleSignificant = [&](Eigen::Index j) {
    const double* dj = d + 4 * j;
    const double var = var_q + sr2 * (n2[0] * dj[0] * dj[0] + n2[1] * dj[1] * dj[1] + n2[2] * dj[2] * dj[2] + n2[3] * dj[3] * dj[3]);
    const double sj = residual(j);
    return sj * sj > z2 * var;
  };

  for (const auto& [k1, k2] : runs)
    out.push_back(detail::makeSlipInterval(dec, n, W, K, k1, k2, residual, sampleSignificant));
  return out;
}

void writeSlipCsv(const std::vector<SlipInterval>& slips, const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("t_start,t_end,wheel,peak,confidence\n");
  for (const SlipInterval& s : slips)
    f.print("{:.6f},{:.6f},{},{:.9g},{:.4f}\n", s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad, s.confidence);
}

}  // namespace omniloc::odometry
