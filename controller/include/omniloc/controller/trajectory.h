#pragma once
// Time-parametrised references x_d(t) = (x [m], y [m], phi [rad]) in the world frame, with
// world velocity xd_d [m/s, m/s, rad/s] and acceleration xdd_d, for the controllers of
// Eq. (3) and Eq. (6). t_s = 0 is the start of the path.
//
// A Path is a chain of segments, each starting where the previous one ends, at rest:
// - moveTo: point-to-point straight line in (x, y) and linear in phi, all three along one
//   trapezoidal profile s(t) in [0, 1] of minimal time with |v| <= v_max, |a| <= a_max
//   (translation) and |omega| <= omega_max, |alpha| <= alpha_max (rotation); a triangle when
//   the cruise speed is not reached. a_max = alpha_max = inf gives a constant-speed move
//   (velocity steps at both ends, acceleration reported 0 there).
// - arc: circular arc about a centre, trapezoidal in arc length. Tangential acceleration is
//   limited to a_max / sqrt(2) and the cruise speed to sqrt(radius * a_max / sqrt(2)), so the
//   total acceleration (tangential plus centripetal) stays within a_max.
// - wait: hold the pose.
// After the end, sample() holds the final pose at rest (a regulation target).

#include <Eigen/Core>
#include <string_view>
#include <vector>

namespace omniloc::controller {

struct MotionLimits {
  double v_max_mps = 0.2;
  double a_max_mps2 = 0.5;
  double omega_max_radps = 1.0;
  double alpha_max_radps2 = 2.0;
};

struct ReferenceSample {
  Eigen::Vector3d x_world = Eigen::Vector3d::Zero();    // (x, y, phi)
  Eigen::Vector3d xd_world = Eigen::Vector3d::Zero();   // (vx, vy, omega)
  Eigen::Vector3d xdd_world = Eigen::Vector3d::Zero();  // (ax, ay, alpha)
};

// Minimal-time rest-to-rest profile over `distance` >= 0 with speed and acceleration bounds.
struct TrapezoidProfile {
  TrapezoidProfile() = default;
  // Throws std::invalid_argument unless distance >= 0, v_max > 0, a_max > 0 (inf allowed).
  TrapezoidProfile(double distance, double v_max, double a_max);
  // Position, speed, acceleration along the profile at t in [0, duration_s()].
  void evaluate(double t_s, double& s, double& v, double& a) const;
  double duration_s() const { return t_acc_s_ * 2 + t_cruise_s_; }
  double peakSpeed() const { return v_peak_; }

 private:
  double distance_ = 0.0, a_ = 0.0, v_peak_ = 0.0, t_acc_s_ = 0.0, t_cruise_s_ = 0.0;
};

class Path {
 public:
  // Path starting at rest at x_start_world; throws std::invalid_argument if not finite.
  explicit Path(const Eigen::Vector3d& x_start_world);

  // Each appender throws std::invalid_argument for non-finite targets or non-positive limits;
  // a move to the current pose (or an arc of zero sweep) adds no segment.
  Path& moveTo(const Eigen::Vector3d& x_goal_world, const MotionLimits& limits);
  Path& line(const Eigen::Vector2d& p_goal_world_m, const MotionLimits& limits);  // phi kept
  Path& spin(double dphi_rad, const MotionLimits& limits);                        // in place
  // Arc about p_centre_world_m through sweep_rad (> 0 counter-clockwise); the start must lie
  // off the centre. heading_follows: phi turns with the sweep (then also within the rotation
  // limits); else phi is kept.
  Path& arc(const Eigen::Vector2d& p_centre_world_m, double sweep_rad, const MotionLimits& limits,
            bool heading_follows = false);
  // Square of side side_m: +x, +y, -x, -y of the world frame from the current position,
  // stopping at each corner; phi kept.
  Path& square(double side_m, const MotionLimits& limits);
  Path& wait(double duration_s);

  // Throws std::invalid_argument for non-finite or negative t_s.
  ReferenceSample sample(double t_s) const;
  double duration_s() const { return segments_.empty() ? 0.0 : segments_.back().t_end_s; }
  const Eigen::Vector3d& start() const { return x_start_; }
  const Eigen::Vector3d& end() const { return x_end_; }
  size_t segmentCount() const { return segments_.size(); }

 private:
  enum class Kind { kMove, kArc, kWait };
  struct Segment {
    Kind kind = Kind::kWait;
    double t_start_s = 0.0, t_end_s = 0.0;
    TrapezoidProfile profile;                          // kMove: s in [0, 1]; kArc: arc length [m]
    Eigen::Vector3d x0 = Eigen::Vector3d::Zero();      // start pose
    Eigen::Vector3d delta = Eigen::Vector3d::Zero();   // kMove: goal - start
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // kArc
    double radius_m = 0.0, angle0_rad = 0.0, direction = 1.0;  // kArc: sign of sweep
    bool heading_follows = false;
  };
  void push(Segment segment, double duration_s);

  Eigen::Vector3d x_start_, x_end_;
  std::vector<Segment> segments_;
};

// Limits of the paper's experiments (speeds are not given in the paper; these are omniloc's).
MotionLimits paperLimits();
// Experiment 1: 40 cm along world y at constant speed speed_mps (short ramps at accel_mps2;
// accel_mps2 = inf for an ideal velocity step), from the origin, phi = 0.
Path paperExp1(double speed_mps = 0.05, double accel_mps2 = 0.5);
// Experiment 2: along x = y from the origin to (0.4, 0.4) m, phi = 0, within `limits`.
Path paperExp2(const MotionLimits& limits = paperLimits());

// A path from a one-line spec, relative to x_start_world (world axes), within `limits`:
//   square:SIDE          the square of side SIDE [m] of Path::square (+x, +y, -x, -y)
//   line:DX,DY           a straight move by (DX, DY) [m], heading kept
//   spin:DEG             a turn in place by DEG [deg]
//   paper-exp1           40 cm along world y (Experiment 1, at limits.v_max_mps)
//   paper-exp2           along x = y to (0.4, 0.4) m (Experiment 2)
// Every spec starts and ends with a 0.5 s wait. Throws std::invalid_argument naming the spec
// and what is wrong.
Path pathFromSpec(std::string_view spec, const Eigen::Vector3d& x_start_world, const MotionLimits& limits);

}  // namespace omniloc::controller
