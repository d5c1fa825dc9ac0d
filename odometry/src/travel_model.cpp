#include <omniloc/odometry/travel_model.h>

#include <Eigen/Cholesky>
#include <cmath>

namespace omniloc::odometry {

MotionFeatures MotionFeatureFilter::update(double dt_s, const Eigen::Vector3d& xi_body) {
  const double alpha = 1.0 - std::exp(-dt_s / terms_.tau_s);
  // Twist of the wheel centre c: v_c = v + w x c.
  const Eigen::Vector2d& c = terms_.wheel_centre_body_m;
  const Eigen::Vector3d xi(xi_body.x() - xi_body.z() * c.y(), xi_body.y() + xi_body.z() * c.x(), xi_body.z());
  m_ += alpha * (xi / dt_s - m_);
  MotionFeatures f;
  const double v2 = m_.x() * m_.x() + m_.y() * m_.y();
  f.h_w = std::tanh(std::abs(m_.z()) / terms_.omega0_rad_s);
  f.h_v = std::tanh(std::sqrt(v2) / terms_.speed0_m_s);
  f.c2 = v2 > 0 ? (m_.x() * m_.x() - m_.y() * m_.y()) / v2 : 0.0;
  return f;
}

TravelModel::TravelModel(const data::Platform& platform) : terms_(platform.motion), filter_(platform.motion) {
  const std::vector<data::WheelGeometry> wheels = platform.layout();
  J_ = data::wheelJacobian(wheels);
  J_pinv_ = (J_.transpose() * J_).ldlt().solve(J_.transpose());
  reverse_.assign(wheels.size(), 1.0);
  for (size_t i = 0; i < wheels.size(); ++i)
    if (wheels[i].radius_reverse_m > 0) reverse_[i] = wheels[i].radius_reverse_m / wheels[i].radius_m;
  active_ = platform.hasTravelModel();
}

void TravelModel::apply(double dt_s, double* dtheta) {
  if (!active_ || !(dt_s > 0)) return;
  const Eigen::Index n = J_.rows();
  Eigen::Map<Eigen::VectorXd> d(dtheta, n);
  for (Eigen::Index i = 0; i < n; ++i)
    if (d(i) < 0) d(i) *= reverse_[static_cast<size_t>(i)];
  if (!terms_.active()) return;
  const Eigen::Vector3d xi = J_pinv_ * d;
  const MotionFeatures f = filter_.update(dt_s, xi);
  const Eigen::Vector3d delta(terms_.translation_while_rotating * f.h_w * xi.x(),
                              terms_.translation_while_rotating * f.h_w * xi.y(),
                              (terms_.rotation_while_translating + terms_.rotation_anisotropy * f.c2) * f.h_v * xi.z());
  d += J_ * delta;
}

void TravelModel::applyAll(const std::vector<double>& t_s, Eigen::MatrixXd& dtheta) {
  if (!active_) return;
  for (Eigen::Index k = 1; k < dtheta.cols(); ++k)
    apply(t_s[static_cast<size_t>(k)] - t_s[static_cast<size_t>(k - 1)], dtheta.col(k).data());
}

}  // namespace omniloc::odometry
