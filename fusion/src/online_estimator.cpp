#include <omniloc/fusion/online_estimator.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/odometry/twist_solver.h>
#include <omniloc/core/se2.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Cholesky>

namespace omniloc::fusion {

std::vector<OdometryIncrement> odometryIncrements(const data::Platform& platform,
                                                  const odometry::OdometryResult& result,
                                                  const IncrementOptions& options) {
  const odometry::DecodedEncoders& d = result.decoded;
  const data::Trajectory& traj = result.trajectory;
  if (d.size() != traj.size() || d.dtheta.cols() != static_cast<Eigen::Index>(d.size()) || d.size() < 2)
    throw std::invalid_argument("odometryIncrements: decoded samples do not match the odometry trajectory");
  const Eigen::MatrixX3d J = data::wheelJacobian(platform.layout());
  const int n = static_cast<int>(J.rows());
  const double q = platform.radPerCount();
  // J_m^+ (twist_solver.h); zero when the wheels left do not determine the twist.
  odometry::MaskedTwistSolver solver(J);
  const Eigen::Matrix3Xd undetermined = Eigen::Matrix3Xd::Zero(3, n);
  auto P = [&](uint32_t mask) -> const Eigen::Matrix3Xd& {
    const Eigen::Matrix3Xd* p = solver.pinv(mask);
    return p ? *p : undetermined;
  };
  std::vector<OdometryIncrement> out;
  out.reserve(d.size() - 1);
  // Slip intervals padded by one detection window each side (their ends are placed within one
  // window, slip.h).
  const double pad_s = options.slip_margin_s;
  size_t slip_index = 0;
  for (size_t k = 1; k < d.size(); ++k) {
    const double t0 = traj.t_s[k - 1], t1 = traj.t_s[k];
    while (slip_index < result.slips.size() && result.slips[slip_index].t_end_s + pad_s < t0) ++slip_index;
    const odometry::SlipInterval* slip = nullptr;
    if (slip_index < result.slips.size() && result.slips[slip_index].t_start_s - pad_s < t1) slip = &result.slips[slip_index];
    const bool inside = slip && k >= slip->first && k <= slip->last;
    uint32_t mask = d.excluded[k];
    if (inside) mask |= 1u << slip->wheel;
    const Eigen::Matrix3Xd& Jp = P(mask);
    const Eigen::VectorXd dtheta = d.dtheta.col(static_cast<Eigen::Index>(k));
    OdometryIncrement inc;
    inc.t_s = t1;
    inc.xi_body = odometry::logRelative(traj.T_world_body[k - 1], traj.T_world_body[k]);
    inc.covariance = odometry::incrementCovariance(Jp, dtheta, q, options.radius_sigma);
    if (slip) {
      // Leave-one-out spread Q_s around the increment used, each wheel weighted by
      // (p_h + 1/N) / 2 (hedged: in the margin the slip may not have been attributed yet).
      inc.covariance *= options.slip_inflation;
      double m = 1.0;
      if (options.slip_systematic) {
        const double lo = slip->t_start_s - pad_s, hi = slip->t_end_s + pad_s;
        const auto first = std::lower_bound(traj.t_s.begin(), traj.t_s.end(), lo);
        const auto last = std::upper_bound(traj.t_s.begin(), traj.t_s.end(), hi);
        m = std::max<double>(1.0, static_cast<double>(last - first));
      }
      const Eigen::Vector3d xi = Jp * dtheta;
      for (int h = 0; h < n; ++h) {
        const double p_h = h < static_cast<int>(slip->wheel_probability.size())
                               ? slip->wheel_probability[static_cast<size_t>(h)] : 1.0 / n;
        const Eigen::Vector3d dx = P(d.excluded[k] | (1u << h)) * dtheta - xi;
        inc.covariance += m * 0.5 * (p_h + 1.0 / n) * dx * dx.transpose();
      }
    }
    out.push_back(inc);
  }
  return out;
}

double chiSquareQuantile(int dof, double p) {
  // Normal quantile (Acklam's rational approximation, relative error < 1.2e-9).
  const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                      1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                      6.680131188771972e+01, -1.328068155288572e+01};
  const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                      -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  const double e[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                      3.754408661907416e+00};
  double z;
  if (p < 0.02425) {
    const double r = std::sqrt(-2 * std::log(p));
    z = (((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5]) /
        ((((e[0] * r + e[1]) * r + e[2]) * r + e[3]) * r + 1);
  } else if (p > 1 - 0.02425) {
    const double r = std::sqrt(-2 * std::log(1 - p));
    z = -(((((c[0] * r + c[1]) * r + c[2]) * r + c[3]) * r + c[4]) * r + c[5]) /
        ((((e[0] * r + e[1]) * r + e[2]) * r + e[3]) * r + 1);
  } else {
    const double r = p - 0.5, r2 = r * r;
    z = (((((a[0] * r2 + a[1]) * r2 + a[2]) * r2 + a[3]) * r2 + a[4]) * r2 + a[5]) * r /
        (((((b[0] * r2 + b[1]) * r2 + b[2]) * r2 + b[3]) * r2 + b[4]) * r2 + 1);
  }
  const double k = dof, h = 2.0 / (9.0 * k);
  const double w = 1.0 - h + z * std::sqrt(h);
  return k * w * w * w;
}

void predict(PoseBelief& belief, const Eigen::Vector3d& xi_body, const Eigen::Matrix3d& Q, double t_s) {
  const mrpt::math::TPose2D x(belief.x_world(0), belief.x_world(1), belief.x_world(2));
  Eigen::Matrix3d A, B;
  odometry::composeArcJacobians(x, xi_body, A, B);
  const mrpt::math::TPose2D y = odometry::composeArc(x, xi_body);
  belief.x_world = {y.x, y.y, y.phi};
  belief.covariance = A * belief.covariance * A.transpose() + B * Q * B.transpose();
  belief.covariance = 0.5 * (belief.covariance + belief.covariance.transpose()).eval();
  belief.t_s = t_s;
}

bool cameraUpdate(PoseBelief& belief, const Eigen::Vector3d& z_world, const Eigen::Matrix3d& R,
                  double gate_d2, double* d2_out) {
  Eigen::Vector3d y = z_world - belief.x_world;
  y(2) = se2::wrapToPi(y(2));
  const Eigen::Matrix3d S = belief.covariance + R;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  const double d2 = y.dot(llt.solve(y));
  if (d2_out) *d2_out = d2;
  if (!(d2 <= gate_d2)) return false;
  const Eigen::Matrix3d K = llt.solve(belief.covariance).transpose();  // P S^-1 (P, S symmetric)
  belief.x_world += K * y;
  const Eigen::Matrix3d IK = Eigen::Matrix3d::Identity() - K;
  belief.covariance = IK * belief.covariance * IK.transpose() + K * R * K.transpose();
  belief.covariance = 0.5 * (belief.covariance + belief.covariance.transpose()).eval();
  return true;
}

OnlineEstimator::OnlineEstimator(const OnlineOptions& options) : options_(options) {
  if (!(options.buffer_s > 0) || !std::isfinite(options.buffer_s))
    throw std::invalid_argument("OnlineEstimator: buffer_s must be > 0");
  if (!(options.gate_probability > 0 && options.gate_probability <= 1))
    throw std::invalid_argument("OnlineEstimator: gate_probability must be in (0, 1]");
  gate_d2_ = options.gate_probability >= 1 ? std::numeric_limits<double>::infinity()
                                           : chiSquareQuantile(3, options.gate_probability);
}

void OnlineEstimator::initialize(double t_s, const Eigen::Vector3d& x_world, const Eigen::Matrix3d& covariance) {
  if (!samples_.empty()) throw std::logic_error("OnlineEstimator::initialize after addOdometry");
  if (!std::isfinite(t_s) || !x_world.allFinite() || !covariance.allFinite())
    throw std::invalid_argument("OnlineEstimator::initialize: non-finite input");
  samples_.push_back({t_s, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), {t_s, x_world, covariance}, true});
}

void OnlineEstimator::addOdometry(double t_s, const Eigen::Vector3d& xi_body, const Eigen::Matrix3d& covariance) {
  if (!std::isfinite(t_s) || !xi_body.allFinite() || !covariance.allFinite())
    throw std::invalid_argument("OnlineEstimator::addOdometry: non-finite input");
  if (!samples_.empty() && !(t_s > samples_.back().t_s))
    throw std::invalid_argument("OnlineEstimator::addOdometry: time not increasing");
  if (samples_.empty()) {
    samples_.push_back({t_s, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero(), {t_s, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero()}, false});
    return;
  }
  samples_.push_back({t_s, xi_body, covariance, {}, false});
  replayFrom(samples_.size() - 2);
  trim();
}

void OnlineEstimator::addCamera(double t_s, const Eigen::Vector3d& z_world, const Eigen::Matrix3d& covariance) {
  if (!std::isfinite(t_s) || !z_world.allFinite() || !covariance.allFinite())
    throw std::invalid_argument("OnlineEstimator::addCamera: non-finite input");
  if (samples_.empty() || t_s <= samples_.front().t_s) {
    ++too_late_;
    return;
  }
  auto pos = std::upper_bound(frames_.begin(), frames_.end(), t_s,
                              [](double t, const Frame& f) { return t < f.t_s; });
  frames_.insert(pos, Frame{t_s, z_world, covariance, 0});
  if (t_s > samples_.back().t_s) return;  // waits for the encoder sample after it
  // Last sample strictly before t_s.
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t_s,
                             [](const Sample& s, double t) { return s.t_s < t; });
  replayFrom(static_cast<size_t>(it - samples_.begin()) - 1);
}

void OnlineEstimator::replayFrom(size_t i) {
  PoseBelief belief = samples_[i].after;
  bool valid = samples_[i].valid;
  int rejections = samples_[i].rejections;
  auto f = std::upper_bound(frames_.begin(), frames_.end(), samples_[i].t_s,
                            [](double t, const Frame& fr) { return t < fr.t_s; });
  for (size_t j = i + 1; j < samples_.size(); ++j) {
    Sample& s = samples_[j];
    const double t0 = samples_[j - 1].t_s, dt = s.t_s - t0;
    double done = 0.0;
    for (; f != frames_.end() && f->t_s <= s.t_s; ++f) {
      const double a = (f->t_s - t0) / dt;
      if (!valid) {
        belief = {f->t_s, f->z, f->R};
        valid = true;
        f->state = 1;
      } else {
        if (a > done) predict(belief, (a - done) * s.xi, (a - done) * s.Q, f->t_s);
        if (options_.reset_after_rejections > 0 && rejections >= options_.reset_after_rejections) {
          belief = {f->t_s, f->z, f->R};
          f->state = 2;
          rejections = 0;
        } else if (cameraUpdate(belief, f->z, f->R, gate_d2_)) {
          f->state = 1;
          rejections = 0;
        } else {
          f->state = -1;
          ++rejections;
        }
      }
      done = a;
    }
    if (valid && done < 1.0) predict(belief, (1.0 - done) * s.xi, (1.0 - done) * s.Q, s.t_s);
    belief.t_s = s.t_s;
    s.after = belief;
    s.valid = valid;
    s.rejections = rejections;
  }
}

void OnlineEstimator::trim() {
  const double t_keep = samples_.back().t_s - options_.buffer_s;
  while (samples_.size() > 2 && samples_[1].t_s < t_keep) {
    samples_.pop_front();
    while (!frames_.empty() && frames_.front().t_s <= samples_.front().t_s) {
      if (frames_.front().state == 1) ++accepted_trimmed_;
      if (frames_.front().state == -1) ++rejected_trimmed_;
      if (frames_.front().state == 2) ++resets_trimmed_;
      frames_.pop_front();
    }
  }
}

const PoseBelief* OnlineEstimator::stateAt(double t_s) const {
  auto it = std::lower_bound(samples_.begin(), samples_.end(), t_s,
                             [](const Sample& s, double t) { return s.t_s < t; });
  if (it == samples_.end() || it->t_s != t_s || !it->valid) return nullptr;
  return &it->after;
}

size_t OnlineEstimator::rejected() const {
  return rejected_trimmed_ + static_cast<size_t>(std::count_if(frames_.begin(), frames_.end(),
                                                               [](const Frame& f) { return f.state == -1; }));
}

size_t OnlineEstimator::resets() const {
  return resets_trimmed_ + static_cast<size_t>(std::count_if(frames_.begin(), frames_.end(),
                                                             [](const Frame& f) { return f.state == 2; }));
}

size_t OnlineEstimator::accepted() const {
  return accepted_trimmed_ + static_cast<size_t>(std::count_if(frames_.begin(), frames_.end(),
                                                               [](const Frame& f) { return f.state == 1; }));
}

}  // namespace omniloc::fusion
