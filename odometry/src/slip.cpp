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

void writeSlipCsv(const std::vector<SlipInterval>& slips, const std::filesystem::path& path) {
  auto f = fmt::output_file(path.string());
  f.print("t_start,t_end,wheel,peak,confidence\n");
  for (const SlipInterval& s : slips)
    f.print("{:.6f},{:.6f},{},{:.9g},{:.4f}\n", s.t_start_s, s.t_end_s, s.wheel + 1, s.peak_rad, s.confidence);
}

}  // namespace omniloc::odometry
