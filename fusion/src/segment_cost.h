#pragma once
// Private: the relative-pose residual of the calibration (see calibration.h for the maths).

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <vector>

#include <ceres/jet.h>
#include <omniloc/core/se2.h>

namespace omniloc::fusion::detail {

// Nominal geometry of the wheels that the parameters act on.
// Row i of J_wheels_twist is [a_eff, s * (p_i x a_eff)] / r_i with a_eff = d_i + rho tan(gamma_i) d_i^perp
// (d_i the drive direction): rho scales the effective roller angle (mecanum rollers carry less
// than their nominal share of lateral motion), s the wheel positions.
struct WheelModel {
  std::vector<double> dx, dy, px, py, tan_roller;
};

// J_twist_wheels = J^+ for the parametrised wheel rows
// [a_x, a_y, (s p_i - b) x a] / (r_i cos gamma_i), b = terms[0..1] the reference point in the
// wheel frame.
template <typename T>
Eigen::Matrix<T, 3, Eigen::Dynamic> leastSquaresMap(const WheelModel& model, const T* radii, const T* geometry,
                                                    const T* terms) {
  const int n = static_cast<int>(model.dx.size());
  Eigen::Matrix<T, Eigen::Dynamic, 3> J(n, 3);
  const T& scale = geometry[0];
  const T& rho = geometry[1];
  for (int i = 0; i < n; ++i) {
    const size_t u = static_cast<size_t>(i);
    const T inv = T(1.0) / radii[i];
    const T t = rho * model.tan_roller[u];
    const T ax = model.dx[u] - t * model.dy[u], ay = model.dy[u] + t * model.dx[u];
    J(i, 0) = ax * inv;
    J(i, 1) = ay * inv;
    J(i, 2) = (scale * (model.px[u] * ay - model.py[u] * ax) - (terms[0] * ay - terms[1] * ax)) * inv;
  }
  const Eigen::Matrix<T, 3, 3> JtJ = J.transpose() * J;
  return JtJ.inverse() * J.transpose();
}

// The wheel-travel terms of one recording (data::MotionTerms, odometry/travel_model.h):
// terms = [b_x, b_y, e_1..e_N, t, r, a]: reverse radius r_i (1 + e_i), motion coefficients;
// features: per encoder sample (h_w, h_v, c2), computed before the solve (empty: no motion terms).
struct TravelTerms {
  const Eigen::Matrix3Xd* features = nullptr;
  bool reverse = false;
};

// Body motion of encoder sample k under the travel terms.
template <typename T>
Eigen::Matrix<T, 3, 1> sampleMotion(const Eigen::Matrix<T, 3, Eigen::Dynamic>& J_twist_wheels,
                                    const Eigen::MatrixXd& dtheta, Eigen::Index k, const T* terms,
                                    const TravelTerms& travel) {
  const Eigen::Index n = dtheta.rows();
  Eigen::Matrix<T, Eigen::Dynamic, 1> d(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v = dtheta(i, k);
    d(i) = travel.reverse && v < 0 ? T(v) * (T(1.0) + terms[2 + i]) : T(v);
  }
  Eigen::Matrix<T, 3, 1> xi = J_twist_wheels * d;
  if (travel.features) {
    const Eigen::Index m = 2 + n;
    const double h_w = (*travel.features)(0, k), h_v = (*travel.features)(1, k), c2 = (*travel.features)(2, k);
    const T ft = T(1.0) + terms[m] * h_w;
    xi(0) *= ft;
    xi(1) *= ft;
    xi(2) *= T(1.0) + (terms[m + 1] + terms[m + 2] * c2) * h_v;
  }
  return xi;
}

// Odometry motion T_a_b from encoder time ta to tb (ta < tb, both inside the log): sample k
// covers (t[k-1], t[k]] with a constant twist, so partial samples are partial arcs (se2::exp).
// Returns false when [ta, tb] leaves the log.
template <typename T>
bool odometryMotion(const Eigen::Matrix<T, 3, Eigen::Dynamic>& J_twist_wheels, const Eigen::MatrixXd& dtheta,
                    const std::vector<double>& t, const T* terms, const TravelTerms& travel, const T& ta,
                    const T& tb, se2::Pose<T>& T_a_b) {
  const double ta_d = se2::scalarPart(ta), tb_d = se2::scalarPart(tb);
  if (!(ta_d > t.front() && tb_d <= t.back() && ta_d < tb_d)) return false;
  const size_t j = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), ta_d) - t.begin());
  T_a_b = se2::identity<T>();
  auto step = [&](size_t k, const T& u) {
    Eigen::Matrix<T, 3, 1> xi = sampleMotion(J_twist_wheels, dtheta, static_cast<Eigen::Index>(k), terms, travel);
    xi *= u;
    T_a_b = se2::compose(T_a_b, se2::exp(xi));
  };
  if (t[j] >= tb_d) {  // both ends inside one sample
    step(j, (tb - ta) / (t[j] - t[j - 1]));
    return true;
  }
  step(j, (T(t[j]) - ta) / (t[j] - t[j - 1]));
  size_t k = j + 1;
  for (; k < t.size() && t[k] <= tb_d; ++k) step(k, T(1.0));
  if (k < t.size() && t[k - 1] < tb_d) step(k, (tb - T(t[k - 1])) / (t[k] - t[k - 1]));
  return true;
}

// Parameter blocks: [0] radii (N), [1] wheel-position scale and roller-angle scale (2),
// [2] travel terms (N + 5, TravelTerms), [3] time offset (1, optional).
class SegmentCost {
 public:
  SegmentCost(const WheelModel* model, const Eigen::MatrixXd* dtheta, const std::vector<double>* t_enc,
              TravelTerms travel, double t_a, double t_b, const Eigen::Vector3d& z, double sigma_xy,
              double sigma_phi, bool has_offset, double fixed_offset)
      : model_(model), dtheta_(dtheta), t_enc_(t_enc), travel_(travel), t_a_(t_a), t_b_(t_b), z_(z),
        inv_sigma_xy_(1.0 / sigma_xy), inv_sigma_phi_(1.0 / sigma_phi), has_offset_(has_offset),
        fixed_offset_(fixed_offset) {}

  template <typename T>
  bool operator()(T const* const* p, T* residual) const {
    const Eigen::Matrix<T, 3, Eigen::Dynamic> J_twist_wheels = leastSquaresMap(*model_, p[0], p[1], p[2]);
    const T offset = has_offset_ ? p[3][0] : T(fixed_offset_);
    se2::Pose<T> T_a_b;
    if (!odometryMotion(J_twist_wheels, *dtheta_, *t_enc_, p[2], travel_, T(t_a_) + offset, T(t_b_) + offset, T_a_b))
      return false;
    residual[0] = (T_a_b.x - z_(0)) * inv_sigma_xy_;
    residual[1] = (T_a_b.y - z_(1)) * inv_sigma_xy_;
    residual[2] = (T_a_b.phi - z_(2)) * inv_sigma_phi_;
    return true;
  }

 private:
  const WheelModel* model_;
  const Eigen::MatrixXd* dtheta_;
  const std::vector<double>* t_enc_;
  TravelTerms travel_;
  double t_a_, t_b_;
  Eigen::Vector3d z_;  // reference motion a -> b in frame a
  double inv_sigma_xy_, inv_sigma_phi_;
  bool has_offset_;
  double fixed_offset_;
};

}  // namespace omniloc::fusion::detail

namespace omniloc::fusion::detail {

// Dead-reckoning residuals of a whole recording: odometry started at reference pose 0 is
// compared with every later reference pose k (z_k = T_ref_0^-1 T_ref_k, unwrapped heading).
// Same parameter blocks as SegmentCost; 3 residuals per pose after the first.
class TrajectoryCost {
 public:
  TrajectoryCost(const WheelModel* model, const Eigen::MatrixXd* dtheta, const std::vector<double>* t_enc,
                 TravelTerms travel, std::vector<double> t_ref, std::vector<Eigen::Vector3d> z, double sigma_xy,
                 double sigma_phi, bool has_offset, double fixed_offset)
      : model_(model), dtheta_(dtheta), t_enc_(t_enc), travel_(travel), t_ref_(std::move(t_ref)), z_(std::move(z)),
        inv_sigma_xy_(1.0 / sigma_xy), inv_sigma_phi_(1.0 / sigma_phi), has_offset_(has_offset),
        fixed_offset_(fixed_offset) {}

  int numResiduals() const { return 3 * static_cast<int>(z_.size()); }

  template <typename T>
  bool operator()(T const* const* p, T* residual) const {
    const Eigen::Matrix<T, 3, Eigen::Dynamic> J_twist_wheels = leastSquaresMap(*model_, p[0], p[1], p[2]);
    const T offset = has_offset_ ? p[3][0] : T(fixed_offset_);
    se2::Pose<T> T_0_k = se2::identity<T>();
    for (size_t k = 0; k < z_.size(); ++k) {
      se2::Pose<T> T_k_next;
      if (!odometryMotion(J_twist_wheels, *dtheta_, *t_enc_, p[2], travel_, T(t_ref_[k]) + offset,
                          T(t_ref_[k + 1]) + offset, T_k_next))
        return false;
      T_0_k = se2::compose(T_0_k, T_k_next);
      residual[3 * k] = (T_0_k.x - z_[k](0)) * inv_sigma_xy_;
      residual[3 * k + 1] = (T_0_k.y - z_[k](1)) * inv_sigma_xy_;
      residual[3 * k + 2] = (T_0_k.phi - z_[k](2)) * inv_sigma_phi_;
    }
    return true;
  }

 private:
  const WheelModel* model_;
  const Eigen::MatrixXd* dtheta_;
  const std::vector<double>* t_enc_;
  TravelTerms travel_;
  std::vector<double> t_ref_;            // reference times, t_ref_[0] the anchor
  std::vector<Eigen::Vector3d> z_;       // z_[k]: pose k + 1 in the anchor frame
  double inv_sigma_xy_, inv_sigma_phi_;
  bool has_offset_;
  double fixed_offset_;
};

}  // namespace omniloc::fusion::detail
