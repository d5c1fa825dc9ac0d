#include <omniloc/replay/slip_camera.h>

#include <omniloc/odometry/integrator.h>

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <fmt/ranges.h>
#include <spdlog/spdlog.h>
#include <mrpt/core/bits_math.h>

namespace omniloc::replay {
namespace {

// Cumulative wheel angles at t (linear between decoded samples); false outside the samples.
bool anglesAt(const odometry::DecodedEncoders& dec, const Eigen::MatrixXd& cumulative, double t, Eigen::VectorXd& out) {
  if (dec.size() < 2 || t < dec.t_s.front() || t > dec.t_s.back()) return false;
  const auto it = std::upper_bound(dec.t_s.begin(), dec.t_s.end(), t);
  const size_t k1 = std::min(static_cast<size_t>(it - dec.t_s.begin()), dec.size() - 1), k0 = k1 - 1;
  const double u = (t - dec.t_s[k0]) / (dec.t_s[k1] - dec.t_s[k0]);
  out = (1 - u) * cumulative.col(static_cast<Eigen::Index>(k0)) + u * cumulative.col(static_cast<Eigen::Index>(k1));
  return true;
}

// Camera poses cover t: bracketing poses each within max_gap_s.
bool covered(const data::Trajectory& cam, double t, double max_gap_s) {
  const auto it = std::lower_bound(cam.t_s.begin(), cam.t_s.end(), t);
  if (it == cam.t_s.end() || it == cam.t_s.begin()) return false;
  return *it - t <= max_gap_s && t - *(it - 1) <= max_gap_s;
}

// d = D - J xi over [t_a, t_b]; false without coverage.
bool disagreement(const odometry::DecodedEncoders& dec, const Eigen::MatrixXd& cumulative, const Eigen::MatrixX3d& J,
                  const data::Trajectory& cam, double t_a, double t_b, double max_gap_s, Eigen::VectorXd& D,
                  Eigen::VectorXd& d) {
  Eigen::VectorXd th_a, th_b;
  if (!covered(cam, t_a, max_gap_s) || !covered(cam, t_b, max_gap_s) || !anglesAt(dec, cumulative, t_a, th_a) ||
      !anglesAt(dec, cumulative, t_b, th_b))
    return false;
  mrpt::math::TPose2D prev, end;
  data::interpolate(cam, t_a, prev);
  data::interpolate(cam, t_b, end);
  Eigen::Vector3d xi = Eigen::Vector3d::Zero();
  for (size_t k = static_cast<size_t>(std::upper_bound(cam.t_s.begin(), cam.t_s.end(), t_a) - cam.t_s.begin());
       k < cam.size() && cam.t_s[k] < t_b; ++k) {
    xi += odometry::logRelative(prev, cam.T_world_body[k]);
    prev = cam.T_world_body[k];
  }
  xi += odometry::logRelative(prev, end);
  D = th_b - th_a;
  d = D - J * xi;
  return true;
}

std::vector<double> probability(const odometry::DecodedEncoders& dec, const Eigen::MatrixXd& cumulative,
                                const data::Platform& platform, const Eigen::MatrixX3d& J, const data::Trajectory& cam,
                                double t_a, double t_b, const CameraSlipOptions& o) {
  Eigen::VectorXd D, d;
  if (!disagreement(dec, cumulative, J, cam, t_a, t_b, o.max_gap_s, D, d)) return {};
  const Eigen::Vector3d R(o.sigma_xy_m * o.sigma_xy_m, o.sigma_xy_m * o.sigma_xy_m, o.sigma_phi_rad * o.sigma_phi_rad);
  const double q = platform.radPerCount();
  Eigen::MatrixXd C = 2.0 * J * R.asDiagonal() * J.transpose();
  for (Eigen::Index i = 0; i < D.size(); ++i) C(i, i) += q * q / 3.0 + std::pow(o.radius_sigma * D(i), 2);
  const Eigen::LLT<Eigen::MatrixXd> llt(C);
  const Eigen::VectorXd Cd = llt.solve(d);
  const Eigen::MatrixXd Ci = llt.solve(Eigen::MatrixXd::Identity(D.size(), D.size()));
  const double dCd = d.dot(Cd);
  std::vector<double> log_l(static_cast<size_t>(D.size()));
  for (Eigen::Index h = 0; h < D.size(); ++h) {
    const double eCe = Ci(h, h), eCd = Cd(h);
    log_l[static_cast<size_t>(h)] = -0.5 * std::log(eCe) - 0.5 * (dCd - eCd * eCd / eCe);
  }
  const double mx = *std::max_element(log_l.begin(), log_l.end());
  double sum = 0;
  for (double& l : log_l) sum += (l = std::exp(l - mx));
  for (double& l : log_l) l /= sum;
  return log_l;
}

Eigen::MatrixXd cumulativeAngles(const odometry::DecodedEncoders& dec) {
  Eigen::MatrixXd c = dec.dtheta;
  for (Eigen::Index k = 1; k < c.cols(); ++k) c.col(k) += c.col(k - 1);
  return c;
}

}  // namespace

std::vector<double> cameraWheelProbability(const odometry::DecodedEncoders& decoded, const data::Platform& platform,
                                           const data::Trajectory& camera, double t_a_s, double t_b_s,
                                           const CameraSlipOptions& options) {
  return probability(decoded, cumulativeAngles(decoded), platform, data::wheelJacobian(platform.layout()), camera,
                     t_a_s, t_b_s, options);
}

std::vector<Eigen::VectorXd> cameraDisagreement(const odometry::DecodedEncoders& decoded,
                                                const data::Platform& platform, const data::Trajectory& camera,
                                                double window_s, double max_gap_s) {
  const Eigen::MatrixXd cumulative = cumulativeAngles(decoded);
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  std::vector<Eigen::VectorXd> out;
  Eigen::VectorXd D, d;
  for (size_t k = 0; k < camera.size(); ++k) {
    const double t = camera.t_s[k];
    if (!disagreement(decoded, cumulative, J, camera, t - window_s, t, max_gap_s, D, d)) continue;
    Eigen::VectorXd row(d.size() + 1);
    row << t, d;
    out.push_back(std::move(row));
  }
  return out;
}

CameraSlipStats identifySlipWheels(const odometry::DecodedEncoders& decoded, const data::Platform& platform,
                                   const data::Trajectory& camera, const CameraSlipOptions& options,
                                   std::vector<odometry::SlipInterval>& slips) {
  CameraSlipStats stats;
  if (slips.empty()) return stats;
  const Eigen::MatrixXd cumulative = cumulativeAngles(decoded);
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  for (odometry::SlipInterval& s : slips) {
    std::vector<double> p = probability(decoded, cumulative, platform, J, camera, s.t_start_s - options.margin_s,
                                        s.t_end_s + options.margin_s, options);
    if (p.empty()) {
      ++stats.without_camera;
      continue;
    }
    spdlog::debug("slip {:.3f}-{:.3f} s: history {::.3f}, camera {::.3f}", s.t_start_s, s.t_end_s, s.wheel_probability, p);
    if (options.combine_with_history && s.wheel_probability.size() == p.size()) {
      double sum = 0;
      for (size_t i = 0; i < p.size(); ++i) sum += (p[i] *= s.wheel_probability[i]);
      if (sum > 0)
        for (double& v : p) v /= sum;
    }
    const int wheel = static_cast<int>(std::max_element(p.begin(), p.end()) - p.begin());
    stats.changed += wheel != s.wheel;
    ++stats.identified;
    s.wheel = wheel;
    s.confidence = p[static_cast<size_t>(wheel)];
    s.wheel_probability = std::move(p);
  }
  return stats;
}

}  // namespace omniloc::replay
