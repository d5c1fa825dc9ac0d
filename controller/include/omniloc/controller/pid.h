#pragma once
// Eq. (4): per-wheel position-based servo law
//   tau = kp * e + kv * de/dt + ki * int(e) dt,
// with e the motor angle error [rad] (Eq. (3)), de/dt its rate [rad/s] and tau the motor
// torque command [N m]. The output is limited to |tau| <= output_limit. Anti-windup:
// conditional integration (the integral does not grow while the output is saturated in the
// direction of the error) plus a bound |int(e)| <= integral_limit on the integrator state.

#include <limits>

namespace omniloc::controller {

struct PidGains {
  double kp = 0.0;                                                  // [N m / rad]
  double kv = 0.0;                                                  // [N m s / rad]
  double ki = 0.0;                                                  // [N m / (rad s)]
  double output_limit = std::numeric_limits<double>::infinity();    // |tau| bound [N m], > 0
  double integral_limit = std::numeric_limits<double>::infinity();  // |int(e)| bound [rad s], > 0
};

class Pid {
 public:
  // Throws std::invalid_argument for negative or non-finite gains or non-positive limits.
  explicit Pid(const PidGains& gains);

  // One step of length dt_s > 0; returns the limited torque. Throws std::invalid_argument for
  // non-finite error / rate or dt_s <= 0.
  double update(double error, double error_rate, double dt_s);
  void reset();

  double integral() const { return integral_; }
  // The last update's unlimited output exceeded output_limit.
  bool saturated() const { return saturated_; }
  const PidGains& gains() const { return gains_; }

 private:
  PidGains gains_;
  double integral_ = 0.0;
  bool saturated_ = false;
};

}  // namespace omniloc::controller
