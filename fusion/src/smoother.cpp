#include <omniloc/fusion/smoother.h>
#include <omniloc/core/se2.h>
#include <omniloc/odometry/integrator.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

namespace omniloc::fusion {
namespace {

struct Node {
  double t_s;
  bool sample;            // an encoder-sample node (output)
  Eigen::Vector3d x_pred, x_filt;
  Eigen::Matrix3d P_pred, P_filt, A;  // A: Jacobian of this node's prediction w.r.t. the previous node
};

}  // namespace

SmootherResult smoothTrajectory(const std::vector<OdometryIncrement>& increments, double t_first_s,
                                const data::Trajectory& camera,
                                const std::vector<Eigen::Matrix3d>& camera_covariance,
                                const SmootherOptions& options) {
  if (camera_covariance.size() != 1 && camera_covariance.size() != camera.size())
    throw std::invalid_argument("smoothTrajectory: camera_covariance must hold 1 or one per camera pose");
  double t_prev = t_first_s;
  for (const OdometryIncrement& inc : increments) {
    if (!(inc.t_s > t_prev) || !inc.xi_body.allFinite() || !inc.covariance.allFinite())
      throw std::invalid_argument("smoothTrajectory: odometry increments must be finite with increasing time");
    t_prev = inc.t_s;
  }
  for (size_t i = 0; i < camera.size(); ++i) {
    const auto& p = camera.T_world_body[i];
    if (!std::isfinite(camera.t_s[i]) || !std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.phi) ||
        (i > 0 && !(camera.t_s[i] > camera.t_s[i - 1])))
      throw std::invalid_argument("smoothTrajectory: camera pose " + std::to_string(i) +
                                  ": non-finite or time not increasing");
  }
  for (const auto& R : camera_covariance)
    if (!R.allFinite()) throw std::invalid_argument("smoothTrajectory: non-finite camera covariance");
  const double gate = options.gate_probability >= 1 ? std::numeric_limits<double>::infinity()
                                                    : chiSquareQuantile(3, options.gate_probability);
  SmootherResult out;
  std::vector<Node> nodes;
  nodes.reserve(increments.size() + camera.size());
  PoseBelief belief;
  bool valid = false;
  size_t c = 0;
  int rejections = 0;
  while (c < camera.size() && camera.t_s[c] <= t_first_s) ++c, ++out.camera_outside;
  auto R_of = [&](size_t i) -> const Eigen::Matrix3d& {
    return camera_covariance.size() == 1 ? camera_covariance[0] : camera_covariance[i];
  };
  // Predicts `belief` by a fraction of an increment and appends the node.
  auto step = [&](const OdometryIncrement& inc, double frac, double t_s, bool sample) {
    Node n;
    n.t_s = t_s;
    n.sample = sample;
    const Eigen::Vector3d xi = frac * inc.xi_body;
    Eigen::Matrix3d B;
    odometry::composeArcJacobians({belief.x_world(0), belief.x_world(1), belief.x_world(2)}, xi, n.A, B);
    predict(belief, xi, frac * inc.covariance, t_s);
    n.x_pred = n.x_filt = belief.x_world;
    n.P_pred = n.P_filt = belief.covariance;
    nodes.push_back(n);
  };
  t_prev = t_first_s;
  for (const OdometryIncrement& inc : increments) {
    const double dt = inc.t_s - t_prev;
    double done = 0.0;
    for (; c < camera.size() && camera.t_s[c] <= inc.t_s; ++c) {
      const double a = (camera.t_s[c] - t_prev) / dt;
      const auto& p = camera.T_world_body[c];
      const Eigen::Vector3d z(p.x, p.y, p.phi);
      if (!valid) {
        belief = {camera.t_s[c], z, R_of(c)};
        valid = true;
        ++out.camera_used;
        Node n{camera.t_s[c], false, z, z, R_of(c), R_of(c), Eigen::Matrix3d::Identity()};
        nodes.push_back(n);
      } else {
        step(inc, a - done, camera.t_s[c], false);  // a > done: camera times increase
        const bool reset = options.reset_after_rejections > 0 && rejections >= options.reset_after_rejections;
        if (reset) {
          belief.covariance += options.reset_variance * Eigen::Matrix3d::Identity();
          nodes.back().P_pred = belief.covariance;
          ++out.resets;
          rejections = 0;
        }
        if (cameraUpdate(belief, z, R_of(c), reset ? std::numeric_limits<double>::infinity() : gate)) {
          rejections = 0;
          ++out.camera_used;
          nodes.back().x_filt = belief.x_world;
          nodes.back().P_filt = belief.covariance;
        } else {
          ++rejections;
          ++out.camera_rejected;
        }
      }
      done = a;
    }
    if (valid) {
      if (done < 1.0) {
        step(inc, 1.0 - done, inc.t_s, true);
      } else {
        nodes.back().sample = true;  // the frame fell on the sample itself
      }
    }
    t_prev = inc.t_s;
  }
  out.camera_outside += camera.size() - c;
  if (nodes.empty()) throw std::invalid_argument("smoothTrajectory: no camera frame inside the odometry's span");
  // RTS backward pass.
  const size_t N = nodes.size();
  std::vector<Eigen::Vector3d> xs(N);
  std::vector<Eigen::Matrix3d> Ps(N);
  xs[N - 1] = nodes[N - 1].x_filt;
  Ps[N - 1] = nodes[N - 1].P_filt;
  for (size_t n = N - 1; n-- > 0;) {
    const Node& a = nodes[n];
    const Node& b = nodes[n + 1];
    const Eigen::Matrix3d G = a.P_filt * b.A.transpose() * b.P_pred.inverse();
    Eigen::Vector3d d = xs[n + 1] - b.x_pred;
    d(2) = se2::wrapToPi(d(2));
    xs[n] = a.x_filt + G * d;
    Ps[n] = a.P_filt + G * (Ps[n + 1] - b.P_pred) * G.transpose();
    Ps[n] = 0.5 * (Ps[n] + Ps[n].transpose()).eval();
  }
  for (size_t n = 0; n < N; ++n) {
    if (!nodes[n].sample) continue;
    if (!xs[n].allFinite() || !Ps[n].allFinite())
      throw std::runtime_error("smoothTrajectory: non-finite smoothed pose at t = " + std::to_string(nodes[n].t_s) +
                               " s (singular predicted covariance)");
    out.fused.push_back(nodes[n].t_s, {xs[n](0), xs[n](1), xs[n](2)});
    out.covariance.push_back(Ps[n]);
    out.filtered.push_back(nodes[n].t_s, {nodes[n].x_filt(0), nodes[n].x_filt(1), nodes[n].x_filt(2)});
    out.filtered_covariance.push_back(nodes[n].P_filt);
  }
  return out;
}

}  // namespace omniloc::fusion
