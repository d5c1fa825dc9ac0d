#pragma once
// Time-parametrised reference motions of the body origin, world frame: pose (x, y, phi)
// [m, m, rad] and its rate. Segments run one after another; each moves along its path with a
// trapezoidal speed profile (v_max, a_max). Private to the simulator until the controller's
// trajectories are folded in.

#include <Eigen/Core>
#include <vector>

namespace omniloc::sim {

struct ReferenceState {
  Eigen::Vector3d pose_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d rate_world = Eigen::Vector3d::Zero();
};

class Reference {
 public:
  explicit Reference(const Eigen::Vector3d& start_world = Eigen::Vector3d::Zero());

  // Straight line (and linear heading change) to `goal`; path length sqrt(dx^2 + dy^2 +
  // (L dphi)^2) with L = 0.25 m, so a pure spin runs at v_max / L rad/s.
  void lineTo(const Eigen::Vector3d& goal_world, double v_max_mps, double a_max_mps2);
  // Circular arc about `centre` through `sweep_rad` (counter-clockwise if positive); the
  // heading turns by heading_gain * sweep.
  void arc(const Eigen::Vector2d& centre_world, double sweep_rad, double heading_gain, double v_max_mps,
           double a_max_mps2);
  void hold(double duration_s);

  ReferenceState at(double t_s) const;
  double duration() const;
  const Eigen::Vector3d& end() const { return end_; }

 private:
  struct Segment {
    enum class Kind { kLine, kArc, kHold } kind = Kind::kHold;
    double t0_s = 0, duration_s = 0, length = 0, v_max = 0, a_max = 0;
    Eigen::Vector3d start = Eigen::Vector3d::Zero();  // pose at the start
    Eigen::Vector3d delta = Eigen::Vector3d::Zero();  // line: pose change
    Eigen::Vector2d centre = Eigen::Vector2d::Zero(); // arc only
    double radius = 0, angle0 = 0, sweep = 0, heading_gain = 0;
  };
  static void profile(const Segment& s, double tau_s, double& pos, double& vel);
  std::vector<Segment> segments_;
  Eigen::Vector3d start_, end_;
};

}  // namespace omniloc::sim
