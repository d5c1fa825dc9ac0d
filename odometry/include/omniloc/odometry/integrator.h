#pragma once
// Dead reckoning on SE(2): each body increment xi = (dx, dy, dphi) is treated as a constant
// body twist over the sample, so T_world_body(k) = T_world_body(k-1) * exp(xi) (exact arc):
//   exp(xi) = (V(dphi) [dx dy]^T, dphi),
//   V = [sin(a)/a, -(1-cos(a))/a; (1-cos(a))/a, sin(a)/a],  a = dphi.

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <Eigen/Core>
#include <mrpt/math/TPose2D.h>

namespace omniloc::odometry {

// T_world_body * exp(xi_body).
mrpt::math::TPose2D composeArc(const mrpt::math::TPose2D& T_world_body, const Eigen::Vector3d& xi_body);

// Least-squares dead reckoning of every encoder sample, starting at the identity at the
// first sample (t on the encoder clock).
data::Trajectory deadReckon(const data::Platform& platform, const data::EncoderLog& log);

// Re-anchors `odometry` so that it passes through `T_world_anchor` at time t_anchor_s:
// T'(t) = T_world_anchor * T(t_anchor)^-1 * T(t). Throws std::invalid_argument if t_anchor_s
// lies outside the odometry's time span.
data::Trajectory anchorAt(const data::Trajectory& odometry, double t_anchor_s,
                          const mrpt::math::TPose2D& T_world_anchor);

}  // namespace omniloc::odometry
