#include <omniloc/render/camera_render.h>
#include <omniloc/sim/simulator.h>

#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace omniloc::sim {
namespace {

data::Platform nominalPlatform() {
  data::Platform p;
  p.wheel_radius_m = 0.1;     // paper: 20 cm wheels
  p.half_base_m = 0.25;       // paper: 500 mm wide
  p.gear_ratio = 20.0;
  p.encoder_counts_per_rev = 2000.0;  // 500-line quadrature encoder on the motor
  p.encoder_bits = 16;
  p.led_positions_body_m = render::defaultLedPositions();  // scalene triangle the tracker identifies
  p.led_height_m = 0.60;
  return p;
}

ScenarioConfig defaults(const std::string& name, uint64_t seed) {
  ScenarioConfig c;
  c.name = name;
  c.seed = seed;
  c.nominal = nominalPlatform();
  // True geometry: effective rolling radii a little below the 0.1 m nominal (tyre and roller
  // compression under ~110 N per wheel), differing per wheel; half base 2 mm wider.
  const std::array<double, kWheels> radii{0.0978, 0.0985, 0.0972, 0.0981};
  std::mt19937_64 rng(seed ^ 0x5eedULL);
  std::uniform_real_distribution<double> phase(0.0, 2.0 * std::numbers::pi);
  for (size_t i = 0; i < kWheels; ++i) {
    c.plant.wheels[i].radius_m = radii[i];
    c.plant.wheels[i].ripple_phase_rad = phase(rng);
  }
  c.plant.half_base_m = 0.252;
  c.plant.chassis.arm_com_body_m = Eigen::Vector2d(0.03, 0.0);
  return c;
}

const Eigen::Vector3d kOrigin = Eigen::Vector3d::Zero();

}  // namespace

const std::vector<ScenarioInfo>& scenarioCatalogue() {
  static const std::vector<ScenarioInfo> list = {
      {"paper-exp1", "40 cm along y at 5 cm/s, only wheels 1 and 3 powered, 2 and 4 free (paper Sec. 4)"},
      {"paper-exp2", "along x = y to (40, 40) cm at 10 cm/s, all four wheels position-controlled (paper Sec. 4)"},
      {"square", "1 m square about the origin at 0.3 m/s, stopping at each corner, heading fixed"},
      {"circle", "one 0.6 m radius circle at 0.3 m/s, heading fixed"},
      {"spin", "turn on the spot +360 deg and back (1.2 rad/s)"},
      {"slippery", "low friction (mu 0.2) with aggressive 2.5 m/s^2 moves"},
      {"uneven-floor", "1 m square with wheel 2 on a 10 mm bump (loads shift to the 2-4 diagonal)"},
      {"calibration", "48 s: exp1 line, exp2 diagonal, square legs, spins both ways; 4 low-friction patches (mu 0.05), one per wheel"},
      {"random", "seeded random waypoints and headings in a 1.4 m box, random speeds"},
  };
  return list;
}

controller::PidGains servoGains(const ScenarioConfig& c) {
  controller::PidGains gains;
  gains.kp = c.servo.kp_Nm_per_rad;
  gains.kv = c.servo.kv_Nms_per_rad;
  gains.ki = c.servo.ki_Nm_per_rad_s;
  gains.output_limit = c.plant.motors[0].torque_limit_Nm;
  gains.integral_limit = c.servo.integral_limit_rad_s;
  return gains;
}

ScenarioConfig makeScenario(const std::string& name, uint64_t seed) {
  ScenarioConfig c = defaults(name, seed);
  using controller::MotionLimits;
  using controller::Path;
  const MotionLimits walk{0.3, 0.5, 1.2, 2.0};
  if (name == "paper-exp1") {
    c.reference = controller::paperExp1();
    c.servo.powered = {true, false, true, false};
  } else if (name == "paper-exp2") {
    c.reference = controller::paperExp2();
  } else if (name == "square" || name == "uneven-floor") {
    c.reference = Path(Eigen::Vector3d(-0.5, -0.5, 0.0));
    c.reference.wait(0.5).square(1.0, walk).wait(0.5);
    if (name == "uneven-floor") c.plant.wheels[1].floor_height_m = 0.010;
  } else if (name == "circle") {
    c.reference = Path(Eigen::Vector3d(0.6, 0.0, 0.0));
    c.reference.wait(0.5).arc(Eigen::Vector2d::Zero(), 2.0 * std::numbers::pi, {0.3, 0.4, 1.2, 2.0}).wait(0.5);
  } else if (name == "spin") {
    c.reference = Path(kOrigin);
    c.reference.wait(0.5).spin(2.0 * std::numbers::pi, walk).wait(0.5).spin(-2.0 * std::numbers::pi, walk).wait(0.5);
  } else if (name == "slippery") {
    c.plant.friction.mu_static = 0.2;
    c.plant.friction.mu_kinetic = 0.15;
    const MotionLimits hard{0.8, 2.5, 3.0, 6.0};
    c.reference = Path(kOrigin);
    c.reference.wait(0.5);
    for (int rep = 0; rep < 3; ++rep)
      c.reference.moveTo(Eigen::Vector3d(0.6, 0.0, 0.0), hard).moveTo(Eigen::Vector3d(0.6, 0.4, 0.5), hard).moveTo(kOrigin, hard);
    c.reference.wait(0.5);
  } else if (name == "calibration") {
    // Paper-like motions, heading 0 except in the spins; each low-friction patch lies where
    // one wheel's contact point passes while that wheel drives (contacts: body + (L,0),
    // (0,-L), (-L,0), (0,L)) and no other wheel's contact passes.
    const MotionLimits exp1{0.05, 0.3, 1.2, 2.0}, exp2{0.1, 0.3, 1.2, 2.0}, leg{0.2, 0.5, 0.8, 1.0};
    c.reference = Path(Eigen::Vector3d(0.0, -0.4, 0.0));
    c.reference.wait(1.0)
        .line(Eigen::Vector2d(0.0, 0.0), exp1).wait(0.8)      // paper exp1: along y
        .line(Eigen::Vector2d(0.4, 0.4), exp2).wait(0.8)      // paper exp2: along x = y
        .line(Eigen::Vector2d(-0.4, 0.4), leg).wait(0.8)      // square legs -x, -y
        .line(Eigen::Vector2d(-0.4, -0.4), leg).wait(0.8)
        .spin(2.0 * std::numbers::pi, leg).wait(0.8)
        .spin(-2.0 * std::numbers::pi, leg).wait(0.8);
    // Grippy floor and a centred arm: the servos' fight over the nominal-Jacobian targets
    // (true radii differ by up to 1.3 %) saturates the motors at about 87 N of traction per
    // wheel, which on the default floor (mu 0.8, wheel 3 unloaded by the forward arm) makes
    // wheel 3 creep; here only the patches make a wheel slip.
    c.plant.friction.mu_static = 1.1;
    c.plant.friction.mu_kinetic = 1.0;
    c.plant.chassis.arm_com_body_m.setZero();
    const double L = c.plant.half_base_m;
    auto patch = [](double x, double y) { return FrictionPatch{Eigen::Vector2d(x, y), 0.05, 0.05, 0.04}; };
    c.plant.friction.patches = {
        patch(L, -0.2),            // wheel 1 in exp1 (body at (0, -0.2))
        patch(0.12, 0.12 - L),     // wheel 2 in exp2 (body at (0.12, 0.12); wheel 1 passes that line 0.25 m later)
        patch(-0.4 - L, 0.0),      // wheel 3 on the -y leg (body at (-0.4, 0))
        patch(0.0, 0.4 + L),       // wheel 4 on the -x leg (body at (0, 0.4))
    };
    c.duration_s = 48.0;
  } else if (name == "random") {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> pos(-0.7, 0.7), yaw(-std::numbers::pi, std::numbers::pi), speed(0.15, 0.4);
    c.reference = Path(kOrigin);
    c.reference.wait(0.5);
    for (int k = 0; k < 8; ++k)
      c.reference.moveTo(Eigen::Vector3d(pos(rng), pos(rng), yaw(rng)), {speed(rng), 0.6, 1.2, 2.0}).wait(0.3);
  } else {
    throw std::invalid_argument("unknown scenario \"" + name + "\"");
  }
  return c;
}

}  // namespace omniloc::sim
