#pragma once
// The window test of slip.h, public: its model (null vector, learned bias, noise variance,
// threshold), shared by detectSlip and fusedOdometry (which slide it over decoded increments),
// and a streaming window over the last window_s of increments for live sources.
//
// Eq. (slip.h) for 4 wheels, n the unit null vector of J^T:
//   s_k = n . dtheta_k - b(dtheta_k)   (b: the learned bias per radian of rigid turn; 0 nominal),
//   S = sum_k s_k over the window,  Q = sum_i n_i^2 Theta_i^2  (Theta_i: wheel i's turn over it),
//   var(S) = q^2/6 + g(Q)   (nominal: g(Q) = sigma_r^2 Q; learned: piecewise linear),
//   flagged when S^2 > z*^2 var(S).
// For one increment (W = 1) the same with Theta_i = dtheta_i.

#include <omniloc/data/platform.h>
#include <omniloc/odometry/slip.h>

#include <cstddef>
#include <deque>

#include <Eigen/Core>

namespace omniloc::odometry {

// slip.h's nominal model: quantisation q^2/6 (q = rad per count) and radius tolerance sigma_r.
SlipNoiseModel nominalSlipNoise(const data::Platform& platform, double radius_tolerance);

class SlipWindowModel {
 public:
  SlipWindowModel() = default;
  // null_vector: nullVector (4 wheels); z_threshold: slipThreshold for the window's duration.
  SlipWindowModel(const Eigen::VectorXd& null_vector, const SlipNoiseModel& model, double z_threshold);

  // s_k of one increment dk[0..3] [rad].
  double residual(const double* dk) const {
    const double s = n[0] * dk[0] + n[1] * dk[1] + n[2] * dk[2] + n[3] * dk[3];
    return bias_ ? s - bias(dk, s) : s;
  }
  // The learned bias of increment dk (out of line: the nominal hot loops stay small).
  [[gnu::noinline]] double bias(const double* dk, double s) const {
    double b = 0;
    for (int i = 0; i < 4; ++i) {
      const double r = dk[i] - n[i] * s;  // rigid part (I - n n^T) dtheta
      b += (r > 0 ? bf_[i] : bb_[i]) * r;
    }
    return b;
  }
  // var(S) at Q (nominal or learned).
  [[gnu::always_inline]] double noiseVariance(double Q) const {
    return nk_ == 0 ? var_q_ + sr2_ * Q : learnedVariance(Q);
  }
  [[gnu::noinline]] double learnedVariance(double Q) const {
    if (Q <= kq_[0]) return var_q_ + kv_[0] * (Q / kq_[0]);  // g(0) = 0 (knots at Q > 0)
    int j = 1;
    while (j < nk_ && kq_[j] < Q) ++j;
    if (j == nk_) return var_q_ + kv_[nk_ - 1];
    return var_q_ + kv_[j - 1] + (Q - kq_[j - 1]) / (kq_[j] - kq_[j - 1]) * (kv_[j] - kv_[j - 1]);
  }
  // var(S) for the wheel turns Th[0..3] over the window [rad].
  [[gnu::always_inline]] double windowVariance(const double* Th) const {
    return noiseVariance(n2_[0] * Th[0] * Th[0] + n2_[1] * Th[1] * Th[1] + n2_[2] * Th[2] * Th[2] +
                         n2_[3] * Th[3] * Th[3]);
  }
  // The test: S^2 > z*^2 var(S).
  [[gnu::always_inline]] bool exceeds(double S, double var) const { return S * S > z2_ * var; }
  double threshold() const { return z_; }  // z*

  double n[4] = {0, 0, 0, 0};  // null vector

 private:
  static constexpr size_t kMaxKnots = 8;
  double n2_[4] = {}, bf_[4] = {}, bb_[4] = {}, var_q_ = 0, sr2_ = 0, z_ = 0, z2_ = 0;
  double kq_[kMaxKnots] = {}, kv_[kMaxKnots] = {};  // learned g(Q)
  int nk_ = 0;
  bool bias_ = false;
};

// The test on a stream: the window holds the increments of the last window_s (t_j > t - window_s,
// the newest included), S and the turns summed anew at each push.
class SlipWindow {
 public:
  // Throws std::invalid_argument unless window_s > 0.
  SlipWindow(const SlipWindowModel& model, double window_s);
  // The increment dtheta[0..3] [rad] ending at t_s (increasing); true when the window is flagged.
  bool push(double t_s, const double* dtheta);

  double sum() const { return S_; }         // S [rad]
  double variance() const { return var_; }  // var(S) [rad^2]
  bool flagged() const { return model_.exceeds(S_, var_); }
  const SlipWindowModel& model() const { return model_; }
  // A new model (a re-learned noise model, same null vector): the window's residuals are
  // re-read with it from the next push on.
  void setModel(const SlipWindowModel& model);
  size_t size() const { return steps_.size(); }  // increments in the window

 private:
  struct Step {
    double t_s, s, dtheta[4];
  };
  SlipWindowModel model_;
  double window_s_;
  std::deque<Step> steps_;
  double S_ = 0, var_ = 0;
};

}  // namespace omniloc::odometry
