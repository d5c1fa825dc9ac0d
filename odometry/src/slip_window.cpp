#include <omniloc/odometry/slip_window.h>

#include <algorithm>
#include <stdexcept>

namespace omniloc::odometry {

SlipNoiseModel nominalSlipNoise(const data::Platform& platform, double radius_tolerance) {
  SlipNoiseModel m;
  const double q = platform.radPerCount();
  m.quantisation_var = q * q / 6.0;
  m.speed_var = radius_tolerance * radius_tolerance;
  return m;
}

SlipWindowModel::SlipWindowModel(const Eigen::VectorXd& nv, const SlipNoiseModel& model, double z_threshold) {
  if (nv.size() != 4) throw std::invalid_argument("slip window test: the null vector is not for 4 wheels");
  for (int i = 0; i < 4; ++i) {
    n[i] = nv(i);
    n2_[i] = n[i] * n[i];
    bf_[i] = model.bias_forward[i];
    bb_[i] = model.bias_backward[i];
    bias_ = bias_ || bf_[i] != 0 || bb_[i] != 0;
  }
  var_q_ = model.quantisation_var;
  sr2_ = model.speed_var;
  nk_ = static_cast<int>(std::min<size_t>(model.knot_q.size(), kMaxKnots));
  for (int j = 0; j < nk_; ++j)
    kq_[j] = model.knot_q[static_cast<size_t>(j)], kv_[j] = model.knot_var[static_cast<size_t>(j)];
  z_ = z_threshold;
  z2_ = z_threshold * z_threshold;
}

SlipWindow::SlipWindow(const SlipWindowModel& model, double window_s) : model_(model), window_s_(window_s) {
  if (!(window_s > 0)) throw std::invalid_argument("slip window test: window_s must be > 0");
}

void SlipWindow::setModel(const SlipWindowModel& model) {
  model_ = model;
  for (Step& w : steps_) w.s = model_.residual(w.dtheta);
}

bool SlipWindow::push(double t_s, const double* dtheta) {
  steps_.push_back({t_s, model_.residual(dtheta), {dtheta[0], dtheta[1], dtheta[2], dtheta[3]}});
  while (steps_.front().t_s <= t_s - window_s_) steps_.pop_front();
  double S = 0, Th[4] = {0, 0, 0, 0};
  for (const Step& w : steps_) {
    S += w.s;
    for (int i = 0; i < 4; ++i) Th[i] += w.dtheta[i];
  }
  S_ = S;
  var_ = model_.windowVariance(Th);
  return flagged();
}

}  // namespace omniloc::odometry
