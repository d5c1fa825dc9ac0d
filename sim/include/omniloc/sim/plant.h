#pragma once
// Physical model of the paper's four-omni-wheel platform (Nakazato et al.), used to generate
// datasets with known truth. SI units throughout unless a name says otherwise.
//
// Frames: world = floor (z up); body = platform centre, x forward, y left. The planar rigid
// chassis is integrated at its centre of mass c (platform + arm), c_body fixed per run.
// Wheels: the paper's layout (data::paperLayout) with the TRUE half base, per-wheel TRUE
// radius and toe (drive axis misalignment); wheel i rolls along its drive direction d_i, its 12 free rollers along the normal.
//
// Contact (per wheel, 1 kHz step dt):
//   slip velocity  u_i = (v_com + omega x rho_i) . d_i - r_eff_i(theta_i) * dtheta_i
//   r_eff_i = r_i (1 + ripple * cos(12 theta_i + phase_i))   (roller ripple)
//   traction impulse P_i along d_i (on the chassis; -r_eff_i P_i on the wheel) solves u_i = 0
//   (rolling) subject to |P_i| <= mu_static N_i dt; a wheel that slid in the previous step
//   is limited by mu_kinetic N_i dt (a friction patch under the wheel's contact point
//   replaces both coefficients). A clamped wheel slips: spin when the wheel surface
//   outruns the ground (r dtheta beyond the contact speed), skid otherwise. Solved jointly for the
//   four wheels (projected Gauss-Seidel on the 4x4 contact mass matrix).
//   Rollers: lateral force -c_roller * (contact velocity . n_i), at most mu_kinetic N_i.
// Normal loads: four vertical springs k_i over floor heights h_i, chassis a rigid plane:
//   N_i = k_i (c0 + h_i - a x_i - b y_i) with sum N = m g, sum N x = m g x_c - m h_c a_x,
//   sum N y = m g y_c - m h_c a_y (quasi-static, a = low-passed body acceleration of the COM);
//   a wheel that would pull (N < 0) lifts off and the rest is re-solved.
// Wheel drive: DC motor (torque limit, back-EMF voltage limit) through a gear of ratio g:
//   J_i dtheta_i/dt = g eta tau_motor - b dtheta - tau_c tanh(dtheta / 0.05) - r_eff P_i/dt,
//   J_i = J_wheel + g^2 J_rotor. An ideal wheel instead follows a commanded rate exactly.

#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <array>
#include <vector>

namespace omniloc::sim {

inline constexpr int kWheels = 4;
using WheelArray = std::array<double, kWheels>;

struct ChassisParams {
  double platform_mass_kg = 15.0;       // paper: about 15 kg, 500 mm wide
  double platform_yaw_inertia_kgm2 = 0.47;  // octagon plate 0.5 m wide, about its centre
  double platform_com_height_m = 0.12;
  double arm_mass_kg = 30.0;            // paper: MOVE MASTER RV-E3 about 30 kg
  double arm_yaw_inertia_kgm2 = 0.15;   // about the arm's own COM
  Eigen::Vector2d arm_com_body_m = Eigen::Vector2d::Zero();  // at the start (Plant::setArmCom moves it)
  double arm_com_height_m = 0.45;
};

struct WheelParams {
  double radius_m = 0.1;            // TRUE rolling radius
  double toe_rad = 0.0;             // drive axis misalignment (added to the drive angle)
  double ripple = 0.002;            // relative radius ripple from the 12 rollers
  double ripple_phase_rad = 0.0;
  double spring_N_per_m = 1.5e4;    // suspension spring (7 mm static deflection)
  double floor_height_m = 0.0;      // floor under this wheel (uneven floor), + = higher
  double wheel_inertia_kgm2 = 0.01; // wheel alone, about its axle
};

struct MotorParams {
  double gear_ratio = 20.0;          // motor revolutions per wheel revolution
  double efficiency = 0.85;
  double torque_limit_Nm = 0.5;      // motor-side torque limit (servo amplifier)
  double torque_constant_Nm_per_A = 0.05;  // = back-EMF constant [V s/rad]
  double resistance_ohm = 1.0;
  double supply_V = 24.0;
  double rotor_inertia_kgm2 = 2.0e-5;
  double viscous_Nms = 0.02;         // wheel-side gear viscous friction
  double coulomb_Nm = 0.15;          // wheel-side gear Coulomb friction
};

// A disc of floor with its own friction (e.g. a wet or polished spot): a wheel whose contact
// point (wheel centre projected on the floor) lies inside uses these coefficients.
struct FrictionPatch {
  Eigen::Vector2d centre_world_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  double mu_static = 0.05;
  double mu_kinetic = 0.04;
};

struct FrictionParams {
  double mu_static = 0.8;
  double mu_kinetic = 0.7;
  double roller_damping_Ns_per_m = 5.0;
  double slip_threshold_mps = 1e-4;  // |u| above this while clamped counts as slip
  std::vector<FrictionPatch> patches;  // low-friction spots; the first one containing the contact wins
};

struct PlantParams {
  ChassisParams chassis;
  std::array<WheelParams, kWheels> wheels;
  std::array<MotorParams, kWheels> motors;
  FrictionParams friction;
  double half_base_m = 0.25;         // TRUE L
  double gravity_mps2 = 9.81;
  int rollers = 12;

  double totalMass() const { return chassis.platform_mass_kg + chassis.arm_mass_kg; }
  Eigen::Vector2d comBody() const;   // c_body
  double comHeight() const;
  double yawInertiaAboutCom() const;
  std::vector<data::WheelGeometry> trueLayout() const;
};

// Quasi-static normal loads [N] for a body-frame COM acceleration a_body (see top).
WheelArray normalLoads(const PlantParams& params, const Eigen::Vector2d& a_body_mps2);

// Per-wheel drive input of one step.
struct WheelDrive {
  enum class Mode { kTorque, kIdealRate };
  Mode mode = Mode::kTorque;
  double motor_torque_Nm = 0.0;      // kTorque: commanded motor torque (before limits)
  double rate_radps = 0.0;           // kIdealRate: wheel rate imposed exactly
};
using DriveArray = std::array<WheelDrive, kWheels>;

class Plant {
 public:
  Plant(const PlantParams& params, const Eigen::Vector3d& T_world_body_start);

  void step(double dt_s, const DriveArray& drive);
  // Moves the arm's centre of mass (body frame) quasi-statically: the body-origin twist is
  // kept, the COM, yaw inertia and loads follow (the arm's own reaction forces are neglected).
  void setArmCom(const Eigen::Vector2d& arm_com_body_m);

  Eigen::Vector3d T_world_body() const;   // body-origin pose (x, y, phi)
  Eigen::Vector3d twistWorld() const;     // body-origin velocity (vx, vy, omega), world frame
  const WheelArray& wheelAngle() const { return theta_rad_; }   // true wheel angles
  const WheelArray& wheelRate() const { return dtheta_radps_; }
  const WheelArray& normalLoad() const { return load_N_; }       // N_i of the last step
  const WheelArray& traction() const { return traction_N_; }     // P_i / dt of the last step
  const WheelArray& slipVelocity() const { return slip_mps_; }   // u_i after the last step
  const std::array<bool, kWheels>& slipping() const { return slipping_; }
  const WheelArray& motorTorque() const { return motor_torque_Nm_; }  // after limits
  // Index into params().friction.patches of the patch under each wheel in the last step, -1 none.
  const std::array<int, kWheels>& patchUnder() const { return patch_under_; }
  const PlantParams& params() const { return p_; }

 private:
  PlantParams p_;
  std::vector<data::WheelGeometry> layout_;
  Eigen::Vector2d c_body_;
  double mass_, inertia_;
  Eigen::Vector3d T_world_body_;                          // body-origin pose
  Eigen::Vector2d v_com_body_ = Eigen::Vector2d::Zero();  // COM velocity, body frame
  double omega_radps_ = 0.0;
  Eigen::Vector2d a_body_filtered_ = Eigen::Vector2d::Zero();
  WheelArray theta_rad_{}, dtheta_radps_{}, load_N_{}, traction_N_{}, slip_mps_{}, motor_torque_Nm_{};
  std::array<bool, kWheels> slipping_{};
  std::array<int, kWheels> patch_under_{-1, -1, -1, -1};
  WheelArray impulse_warm_{};
};

}  // namespace omniloc::sim
