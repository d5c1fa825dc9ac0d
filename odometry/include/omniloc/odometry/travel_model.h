#pragma once
// Effective wheel travel beyond the rigid model (data::MotionTerms, reverse radii;
// platform.h): raw wheel angle increments in, increments out whose least-squares body motion is
// the model's. Per sample, causal (the same offline and live):
//   1. reverse radius: dtheta_i *= radius_reverse_i / radius_i while dtheta_i < 0;
//   2. xi = J^+ dtheta; the moving average m of the twist xi / dt (time constant tau_s) gives
//      h_w, h_v, c2 and S = diag(1 + t h_w, 1 + t h_w, 1 + (r + a c2) h_v);
//   3. dtheta += J (S - I) xi, so that J^+ dtheta = S xi and the slip residual
//      (I - J J^+) dtheta is unchanged.

#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <vector>

namespace omniloc::odometry {

// The smoothed-motion features of the motion terms for one sample.
struct MotionFeatures {
  double h_w = 0, h_v = 0, c2 = 0;
};

// Causal moving average of the body twist and its features.
class MotionFeatureFilter {
 public:
  explicit MotionFeatureFilter(const data::MotionTerms& terms) : terms_(terms) {}
  // xi_body: body increment [m, m, rad] over dt_s > 0 seconds (moved to the wheel centre here).
  MotionFeatures update(double dt_s, const Eigen::Vector3d& xi_body);
  void reset() { m_.setZero(); }

 private:
  data::MotionTerms terms_;
  Eigen::Vector3d m_ = Eigen::Vector3d::Zero();
};

class TravelModel {
 public:
  explicit TravelModel(const data::Platform& platform);
  // False when the platform has the rigid model only (apply() would change nothing).
  bool active() const { return active_; }
  void reset() { filter_.reset(); }
  // One sample of dt_s seconds: N raw increments [rad] in place. dt_s <= 0 leaves them as they are.
  void apply(double dt_s, double* dtheta);
  // Columns 1..K-1 of an N x K increment matrix with sample times t_s (column 0: the start).
  void applyAll(const std::vector<double>& t_s, Eigen::MatrixXd& dtheta);

 private:
  bool active_ = false;
  data::MotionTerms terms_;
  Eigen::MatrixX3d J_;           // J_wheels_twist (forward radii)
  Eigen::Matrix3Xd J_pinv_;
  std::vector<double> reverse_;  // radius_reverse / radius per wheel (1 = as forward)
  MotionFeatureFilter filter_;
};

}  // namespace omniloc::odometry
