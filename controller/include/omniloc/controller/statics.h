#pragma once
// Wheel normal loads of a rigid chassis on four vertical springs (small tilts).
// Spring i sits above wheel i's contact point p_i = (x_i, y_i) (body frame), stiffness k_i;
// the floor under wheel i is raised by h_i (negative: lowered). The chassis plane at p is
// z(p) = z0 + g_x x + g_y y, the load N_i = k_i (h_i - z(p_i)) (compression); equilibrium
// with the weight W at the centre of mass c:
//   sum N_i = W,  sum N_i x_i = W c_x,  sum N_i y_i = W c_y.
// A spring that would be in tension lifts its wheel (N_i = 0) and the chassis rests on the
// other three, which then carry the load statically determinately.
// With equal stiffness on a flat floor in the paper's layout, N1 + N3 = N2 + N4 for any
// centre of mass (the loads are affine in the position).

#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <vector>

namespace omniloc::controller {

struct Suspension {
  double weight_N = 0.0;                                           // m g, > 0
  Eigen::Vector2d p_com_body_m = Eigen::Vector2d::Zero();          // centre of mass projection
  Eigen::Vector4d stiffness_Npm = Eigen::Vector4d::Constant(2e4);  // k_i > 0
  Eigen::Vector4d floor_height_m = Eigen::Vector4d::Zero();        // h_i
};

struct WheelLoads {
  Eigen::Vector4d normal_N = Eigen::Vector4d::Zero();
  int lifted_wheel = -1;  // 0-based index of a wheel off the floor, -1 if all touch
};

// Throws std::invalid_argument for bad parameters (not 4 wheels, W <= 0, k_i <= 0,
// non-finite values) or when the platform tips (centre of mass outside the supports).
WheelLoads wheelNormalLoads(const std::vector<data::WheelGeometry>& wheels,
                            const Suspension& suspension);

}  // namespace omniloc::controller
