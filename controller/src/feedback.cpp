#include <omniloc/controller/feedback.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace omniloc::controller {

namespace {
Eigen::Vector2d positionEigenvalues(const Eigen::Matrix3d& P) {
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(P.topLeftCorner<2, 2>(), Eigen::EigenvaluesOnly).eigenvalues();
}
}  // namespace

double positionSigma(const Eigen::Matrix3d& P) { return std::sqrt(std::max(positionEigenvalues(P).maxCoeff(), 0.0)); }

std::string_view stopReasonName(StopReason reason) {
  switch (reason) {
    case StopReason::kNone:
      return "none";
    case StopReason::kStale:
      return "stale";
    case StopReason::kUncertain:
      return "uncertain";
    case StopReason::kInvalid:
      return "invalid";
  }
  return "?";
}

FeedbackSupervisor::FeedbackSupervisor(const SupervisorLimits& limits) : limits_(limits) {
  for (double v : {limits.max_age_s, limits.max_position_sigma_m, limits.max_heading_sigma_rad})
    if (!std::isfinite(v) || !(v > 0))
      throw std::invalid_argument(
          fmt::format("FeedbackSupervisor: limits must be finite and > 0, got {}", v));
}

bool FeedbackSupervisor::update(double t_now_s, const PoseEstimate* e) {
  if (stopped()) return false;
  auto stop = [&](StopReason r) {
    reason_ = r;
    t_stop_s_ = t_now_s;
    return false;
  };
  if (!e) return stop(StopReason::kStale);
  if (!std::isfinite(t_now_s) || !std::isfinite(e->t_s) || !e->x_world.allFinite() ||
      !e->xd_world.allFinite() || !e->covariance.allFinite())
    return stop(StopReason::kInvalid);
  if (e->t_s > t_now_s + limits_.max_age_s) return stop(StopReason::kInvalid);
  if (t_now_s - e->t_s > limits_.max_age_s) return stop(StopReason::kStale);
  const Eigen::Matrix3d& P = e->covariance;
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * (1.0 + P.cwiseAbs().maxCoeff()) ||
      P(2, 2) < 0)
    return stop(StopReason::kInvalid);
  const Eigen::Vector2d eig = positionEigenvalues(P);
  if (eig.minCoeff() < -1e-15) return stop(StopReason::kInvalid);
  if (std::sqrt(std::max(eig.maxCoeff(), 0.0)) > limits_.max_position_sigma_m ||
      std::sqrt(P(2, 2)) > limits_.max_heading_sigma_rad)
    return stop(StopReason::kUncertain);
  return true;
}

Eigen::Vector4d brakeTorques(const Eigen::Vector4d& wheel_rate_radps, double damping_Nms,
                             double torque_limit_Nm) {
  if (!wheel_rate_radps.allFinite())
    throw std::invalid_argument("brakeTorques: wheel rates not finite");
  if (!std::isfinite(damping_Nms) || !(damping_Nms > 0) || !std::isfinite(torque_limit_Nm) ||
      !(torque_limit_Nm > 0))
    throw std::invalid_argument(fmt::format(
        "brakeTorques: damping and limit must be > 0, got {}, {}", damping_Nms, torque_limit_Nm));
  return (-damping_Nms * wheel_rate_radps).cwiseMax(-torque_limit_Nm).cwiseMin(torque_limit_Nm);
}

}  // namespace omniloc::controller
