#include <omniloc/controller/pid.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

Pid::Pid(const PidGains& gains) : gains_(gains) {
  auto gain = [](double v, const char* name) {
    if (!std::isfinite(v) || v < 0)
      throw std::invalid_argument(fmt::format("Pid: {} must be finite and >= 0, got {}", name, v));
  };
  gain(gains.kp, "kp");
  gain(gains.kv, "kv");
  gain(gains.ki, "ki");
  if (!(gains.output_limit > 0))
    throw std::invalid_argument(
        fmt::format("Pid: output_limit must be > 0, got {}", gains.output_limit));
  if (!(gains.integral_limit > 0))
    throw std::invalid_argument(
        fmt::format("Pid: integral_limit must be > 0, got {}", gains.integral_limit));
}

double Pid::update(double error, double error_rate, double dt_s) {
  if (!std::isfinite(error) || !std::isfinite(error_rate))
    throw std::invalid_argument(
        fmt::format("Pid::update: non-finite error {} or rate {}", error, error_rate));
  if (!std::isfinite(dt_s) || !(dt_s > 0))
    throw std::invalid_argument(fmt::format("Pid::update: dt_s must be > 0, got {}", dt_s));
  const double pd = gains_.kp * error + gains_.kv * error_rate;
  const double candidate =
      std::clamp(integral_ + error * dt_s, -gains_.integral_limit, gains_.integral_limit);
  const double u_candidate = pd + gains_.ki * candidate;
  // Conditional integration: keep the old integral when the candidate output saturates and
  // integrating would push it further into saturation.
  const bool winds_up =
      std::abs(u_candidate) > gains_.output_limit && (candidate - integral_) * u_candidate > 0;
  if (!winds_up) integral_ = candidate;
  const double u = pd + gains_.ki * integral_;
  saturated_ = std::abs(u) > gains_.output_limit;
  return std::clamp(u, -gains_.output_limit, gains_.output_limit);
}

void Pid::reset() {
  integral_ = 0.0;
  saturated_ = false;
}

}  // namespace omniloc::controller
