#include <omniloc/data/encoders.h>
#include <omniloc/data/error.h>
#include <omniloc/odometry/encoder_decoder.h>
#include <omniloc/odometry/integrator.h>
#include <omniloc/sim/simulator.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc::sim {
namespace {

using test::slurp;

int runCli(const std::string& args) { return std::system((std::string(OMNILOC_BINARY) + " " + args + " > /dev/null 2>&1").c_str()); }

TEST(Sim, EncodersAreByteIdenticalForASeed) {
  test::TempDir dir;
  const auto a = dir.path() / "a", b = dir.path() / "b", c = dir.path() / "c";
  ASSERT_EQ(runCli("sim --scenario random --seed 7 --duration 6 --no-video --out " + a.string()), 0);
  ASSERT_EQ(runCli("sim --scenario random --seed 7 --duration 6 --no-video --out " + b.string()), 0);
  ASSERT_EQ(runCli("sim --scenario random --seed 8 --duration 6 --no-video --out " + c.string()), 0);
  const std::string ea = slurp(a / "encoders.csv");
  EXPECT_GT(ea.size(), 1000u);
  EXPECT_EQ(ea, slurp(b / "encoders.csv"));
  EXPECT_EQ(slurp(a / "truth.json"), slurp(b / "truth.json"));
  EXPECT_NE(ea, slurp(c / "encoders.csv"));
  // The folder reads back with the dataset readers; `replay` anchors on groundtruth.tum.
  const data::EncoderLog log = data::readEncoders(a / "encoders.csv");
  EXPECT_EQ(log.wheel_count, 4);
  for (const auto& d : {a, b, c}) EXPECT_EQ(runCli("replay " + d.string() + " --out " + (d / "odo").string()), 0);
}

// High friction, equal loads, no ripple: every wheel rolls, so the encoder increments equal
// the TRUE-geometry Jacobian applied to the true body motion, to the encoder quantisation.
TEST(Sim, NoSlipEncodersMatchWheelJacobianKinematics) {
  ScenarioConfig c = makeScenario("random", 3);
  c.duration_s = 12.0;
  c.plant.friction.mu_static = 5.0;
  c.plant.friction.mu_kinetic = 5.0;
  c.plant.chassis.arm_com_body_m.setZero();
  for (WheelParams& w : c.plant.wheels) w.ripple = 0.0;
  c.encoders.jitter_s = 0.0;
  const WheelArray loads = normalLoads(c.plant, Eigen::Vector2d::Zero());
  for (double n : loads) EXPECT_NEAR(n, loads[0], 1e-9);
  const SimResult r = simulate(c);
  EXPECT_TRUE(r.slips.empty());

  const Eigen::MatrixX3d J = data::wheelJacobian(c.plant.trueLayout());
  const Eigen::MatrixXd dtheta = odometry::wheelIncrements(r.encoders, c.nominal);
  const double rad_per_count = c.nominal.radPerCount();
  // Predicted wheel angles from the true motion of every 1 ms physics step (one arc each).
  const size_t per_sample = (r.truth_1khz.size() - 1) / (r.groundtruth.size() - 1);
  ASSERT_EQ(per_sample, 5u);
  Eigen::Vector4d measured = Eigen::Vector4d::Zero(), predicted = Eigen::Vector4d::Zero();
  double worst_counts = 0.0, travel = 0.0;
  for (size_t k = 1; k < r.groundtruth.size(); ++k) {
    for (size_t s = (k - 1) * per_sample; s < k * per_sample; ++s) {
      const Eigen::Vector3d xi = odometry::logRelative(r.truth_1khz.T_world_body[s], r.truth_1khz.T_world_body[s + 1]);
      travel += xi.head<2>().norm();
      predicted += J * xi;
    }
    measured += dtheta.col(static_cast<Eigen::Index>(k));
    worst_counts = std::max(worst_counts, (measured - predicted).cwiseAbs().maxCoeff() / rad_per_count);
  }
  EXPECT_GT(travel, 2.0);
  // Cumulative counts are floor(theta / count): off by less than one count.
  EXPECT_LT(worst_counts, 1.0 + 1e-6) << "travel " << travel << " m";
  std::printf("[sim] no-slip kinematics: worst cumulative encoder residual %.3f counts over %.2f m\n", worst_counts, travel);
}

// Low friction: slip starts exactly where the traction the same motion demands (with
// friction ample, mu 5) first exceeds mu_static * N; truth.json lists it.
TEST(Sim, LowFrictionSlipsWhereDemandExceedsMuN) {
  // The first 1.2 s (one hard move): later moves unload a wheel to lift-off even on mu 5.
  ScenarioConfig high = makeScenario("slippery", 1);
  high.duration_s = 1.2;
  const double mu_low = high.plant.friction.mu_static;
  high.plant.friction.mu_static = high.plant.friction.mu_kinetic = 5.0;
  double first_demand = -1;
  int demand_wheel = 0;
  const SimResult rh = simulate(high, [&](double t, const Plant& p) {
    for (int i = 0; i < kWheels; ++i)
      if (first_demand < 0 && std::abs(p.traction()[static_cast<size_t>(i)]) > mu_low * p.normalLoad()[static_cast<size_t>(i)]) {
        first_demand = t;
        demand_wheel = i + 1;
      }
  });
  EXPECT_TRUE(rh.slips.empty());
  ASSERT_GT(first_demand, 0);

  ScenarioConfig low = makeScenario("slippery", 1);
  low.duration_s = 1.2;
  int clamped_not_at_limit = 0, slip_steps = 0;
  const SimResult rl = simulate(low, [&](double, const Plant& p) {
    for (size_t i = 0; i < kWheels; ++i)
      if (p.slipping()[i]) {
        ++slip_steps;
        // A slipping wheel transmits exactly the friction limit (mu_static at onset, else mu_kinetic).
        const double f = std::abs(p.traction()[i]), n = p.normalLoad()[i];
        if (std::abs(f - low.plant.friction.mu_kinetic * n) > 1e-6 * n && std::abs(f - low.plant.friction.mu_static * n) > 1e-6 * n)
          ++clamped_not_at_limit;
      }
  });
  ASSERT_FALSE(rl.slips.empty());
  EXPECT_GT(slip_steps, 50);
  EXPECT_EQ(clamped_not_at_limit, 0);
  const Interval& first = rl.slips.front();
  EXPECT_NEAR(first.t_start_s, first_demand, 0.005);
  EXPECT_EQ(first.index, demand_wheel);

  test::TempDir dir;
  writeDataset(low, rl, dir.path());
  const nlohmann::json truth = nlohmann::json::parse(slurp(dir.path() / "truth.json"));
  ASSERT_EQ(truth["slip_intervals"].size(), rl.slips.size());
  EXPECT_DOUBLE_EQ(truth["slip_intervals"][0][0].get<double>(), first.t_start_s);
  EXPECT_EQ(truth["slip_intervals"][0][2].get<int>(), first.index);
  std::printf("[sim] slippery: demand exceeds mu N first at %.3f s (wheel %d); first slip %.3f s (wheel %d); %zu intervals\n",
              first_demand, demand_wheel, first.t_start_s, first.index, rl.slips.size());
}

// Four springs over a floor with wheel 2 raised h: the twist (warp) mode k h / 4 moves load to
// the 2-4 diagonal; a COM offset x_c loads wheel 1 by W x_c / (2 L) more than the mean.
TEST(Sim, UnevenFloorLoadsMatchStatics) {
  ScenarioConfig c = makeScenario("uneven-floor", 1);
  c.plant.chassis.arm_com_body_m.setZero();
  const double W = c.plant.totalMass() * c.plant.gravity_mps2, k = c.plant.wheels[0].spring_N_per_m;
  const double h = c.plant.wheels[1].floor_height_m;
  ASSERT_GT(h, 0.0);
  const WheelArray N = normalLoads(c.plant, Eigen::Vector2d::Zero());
  EXPECT_NEAR(N[0], W / 4 - k * h / 4, 1e-9);
  EXPECT_NEAR(N[1], W / 4 + k * h / 4, 1e-9);
  EXPECT_NEAR(N[2], W / 4 - k * h / 4, 1e-9);
  EXPECT_NEAR(N[3], W / 4 + k * h / 4, 1e-9);

  c.plant.wheels[1].floor_height_m = 0.0;
  c.plant.chassis.arm_com_body_m = Eigen::Vector2d(0.06, 0.0);
  const double xc = c.plant.comBody().x(), L = c.plant.half_base_m;
  const WheelArray M = normalLoads(c.plant, Eigen::Vector2d::Zero());
  EXPECT_NEAR(M[0], W / 4 + W * xc / (2 * L), 1e-9);
  EXPECT_NEAR(M[2], W / 4 - W * xc / (2 * L), 1e-9);
  EXPECT_NEAR(M[1], W / 4, 1e-9);
  // Forward acceleration a moves m h_c a / (2 L) from the front wheel to the rear one.
  const double a = 1.0, m = c.plant.totalMass(), hc = c.plant.comHeight();
  const WheelArray A = normalLoads(c.plant, Eigen::Vector2d(a, 0.0));
  EXPECT_NEAR(A[0] - M[0], -m * hc * a / (2 * L), 1e-9);
  EXPECT_NEAR(A[2] - M[2], m * hc * a / (2 * L), 1e-9);

  // A bump higher than the springs can take lifts the other diagonal off: three wheels carry all.
  c.plant.chassis.arm_com_body_m.setZero();
  c.plant.wheels[1].floor_height_m = 0.05;
  const WheelArray B = normalLoads(c.plant, Eigen::Vector2d::Zero());
  EXPECT_NEAR(B[0] + B[1] + B[2] + B[3], W, 1e-9);
  EXPECT_TRUE(B[0] == 0.0 || B[2] == 0.0);

  // The simulated run carries the loads of the statics while at rest.
  c = makeScenario("uneven-floor", 1);
  c.duration_s = 0.3;  // the scenario holds still for 0.5 s first
  const SimResult r = simulate(c);
  const WheelArray S = normalLoads(c.plant, Eigen::Vector2d::Zero());
  for (size_t i = 0; i < kWheels; ++i) EXPECT_NEAR(r.mean_normal_load_N[i], S[i], 1e-6);
  std::printf("[sim] uneven floor (wheel 2 +%.0f mm): loads %.1f %.1f %.1f %.1f N\n", h * 1e3, S[0], S[1], S[2], S[3]);
}

// The arm's COM moves while the platform waits: the loads follow the statics of the new COM.
TEST(Sim, MovingArmShiftsLoadsAsStaticsPredict) {
  ScenarioConfig c = makeScenario("square", 1);
  c.duration_s = 0.45;  // the square waits 0.5 s first
  c.arm_moves = {{0.05, 0.25, Eigen::Vector2d(0.12, -0.08)}};
  WheelArray last{};
  const SimResult r = simulate(c, [&](double, const Plant& p) { last = p.normalLoad(); });
  ScenarioConfig moved = c;
  moved.plant.chassis.arm_com_body_m = Eigen::Vector2d(0.12, -0.08);
  const WheelArray before = normalLoads(c.plant, Eigen::Vector2d::Zero());
  const WheelArray after = normalLoads(moved.plant, Eigen::Vector2d::Zero());
  for (size_t i = 0; i < kWheels; ++i) EXPECT_NEAR(last[i], after[i], 1e-6);
  EXPECT_GT(std::abs(after[0] - before[0]), 10.0);  // a visible shift (N)
  EXPECT_GT(std::abs(after[1] - before[1]), 10.0);
  EXPECT_TRUE(r.slips.empty());
}

TEST(Sim, ConfigErrorsNameFileLineAndKey) {
  test::TempDir dir;
  ScenarioConfig c = makeScenario("square", 1);
  const auto bad_number = dir.write("a.yaml", "# comment\nmu_static: 0.9\nwheel_radii: 0.1, 0.1, x, 0.1\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, bad_number); },
                                      bad_number.string() + ":3: wheel_radii: not a number: \"x\"");
  const auto count = dir.write("b.yaml", "arm_com: 0.1\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, count); },
                                      count.string() + ":1: arm_com: expected 2 value(s), got 1");
  const auto unknown = dir.write("c.yaml", "\nmu: 0.3\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, unknown); },
                                      unknown.string() + ":2: mu: unknown key (omniloc sim --help lists the keys)");
  const auto range = dir.write("d.yaml", "drop_probability: 0.9\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, range); },
                                      range.string() + ":1: drop_probability: 0.9 outside [0, 0.5]");
  const auto mu = dir.write("e.yaml", "mu_kinetic: 0.9\n");
  c = makeScenario("square", 1);
  test::expectError<data::InputError>([&] { applyConfigFile(c, mu); },
                                      mu.string() + ":1: mu_kinetic: 0.9 exceeds mu_static 0.8");
  c = makeScenario("square", 1);
  const auto rate = dir.write("g.yaml", "encoder_rate: 300\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, rate); },
                                      rate.string() + ":1: encoder_rate: 300 Hz does not divide the 1 kHz physics rate");
  const auto jitter = dir.write("h.yaml", "encoder_rate: 500\nencoder_jitter: 0.001\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, jitter); },
                                      jitter.string() + ":2: encoder_jitter: 0.001 s must stay below half the logging period (500 Hz)");
  const auto substeps = dir.write("i.yaml", "physics_substeps: 2.5\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, substeps); },
                                      substeps.string() + ":1: physics_substeps: expected an integer, got 2.5");
  const auto tag_small = dir.write("j.yaml", "apriltag: 0.01, 0\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, tag_small); },
                                      tag_small.string() + ":1: apriltag: tag edge 0.01 m outside [0.02, 1]");
  const auto tag_id = dir.write("k.yaml", "apriltag: 0.24, 2.5\n");
  test::expectError<data::InputError>([&] { applyConfigFile(c, tag_id); },
                                      tag_id.string() + ":1: apriltag: tag id must be an integer, got 2.5");
  c = makeScenario("square", 1);
  EXPECT_EQ(c.nominal.marker, data::MarkerKind::kLeds);
  applyConfigFile(c, dir.write("l.yaml", "apriltag: 0.3, 17\n"));
  EXPECT_EQ(c.nominal.marker, data::MarkerKind::kAprilTag);
  ASSERT_TRUE(c.nominal.apriltag);
  EXPECT_EQ(c.nominal.apriltag->size_m, 0.3);
  EXPECT_EQ(c.nominal.apriltag->id, 17);
  c = makeScenario("square", 1);
  const auto good = dir.write("f.yaml", "mu_static: 0.3 # low\nmu_kinetic: 0.25\nfloor_heights: 0, 0.01, 0, 0\n");
  applyConfigFile(c, good);
  EXPECT_EQ(c.plant.friction.mu_static, 0.3);
  EXPECT_EQ(c.plant.wheels[1].floor_height_m, 0.01);
  EXPECT_EQ(runCli("sim --scenario square --no-video --config " + bad_number.string() + " --out " + (dir.path() / "o").string()) >> 8, 2);
  EXPECT_NE(runCli("sim --scenario nope --out " + (dir.path() / "o").string()), 0);
}

}  // namespace
}  // namespace omniloc::sim

namespace omniloc::sim {
namespace {

struct PaperRun {
  double true_travel_m, odometry_travel_m, odometry_error_m, slip_m;
  size_t slip_intervals;
  Eigen::Vector4d s_m = Eigen::Vector4d::Zero();  // signed slip integral of u_i per wheel
  double max_redundant_m = 0.0;                   // max over time of |n . s|
  WheelArray load_min_N{1e9, 1e9, 1e9, 1e9}, load_max_N{};  // normal load range per wheel
};

// Redundant direction of the paper layout: n^T J = 0 for any L and radii (n spans ker J^T).
const Eigen::Vector4d kRedundant(0.5, -0.5, 0.5, -0.5);
// Pose effect of a slip integral s, J^+ s of the paper layout (x: (s2 - s4) / 2, y: (s1 - s3) / 2).
double poseOfSlip(const Eigen::Vector4d& s) { return 0.5 * std::hypot(s(1) - s(3), s(0) - s(2)); }

// Runs a paper scenario and dead-reckons its encoders on the NOMINAL platform; `edit` changes
// the scenario first (servo gains, COM height).
PaperRun runPaper(const std::string& name, bool true_targets, bool ideal = false, bool ripple = true,
                  const std::function<void(ScenarioConfig&)>& edit = {}) {
  ScenarioConfig c = makeScenario(name, 1);
  c.servo.true_geometry_targets = true_targets;
  c.servo.ideal = ideal;
  if (!ripple)
    for (WheelParams& w : c.plant.wheels) w.ripple = 0.0;
  if (edit) edit(c);
  PaperRun p{};
  const SimResult r = simulate(c, [&](double, const Plant& plant) {
    for (size_t i = 0; i < kWheels; ++i) {
      p.s_m(static_cast<Eigen::Index>(i)) += plant.slipVelocity()[i] * c.dt_s;
      p.load_min_N[i] = std::min(p.load_min_N[i], plant.normalLoad()[i]);
      p.load_max_N[i] = std::max(p.load_max_N[i], plant.normalLoad()[i]);
    }
    p.max_redundant_m = std::max(p.max_redundant_m, std::abs(kRedundant.dot(p.s_m)));
  });
  const data::Trajectory odo = odometry::deadReckon(c.nominal, r.encoders);
  const mrpt::math::TPose2D& a = r.groundtruth.T_world_body.front();
  const mrpt::math::TPose2D& t = r.groundtruth.T_world_body.back();
  const mrpt::math::TPose2D& o = odo.T_world_body.back();  // starts at the identity = start pose
  p.true_travel_m = std::hypot(t.x - a.x, t.y - a.y);
  p.odometry_travel_m = std::hypot(o.x, o.y);
  p.odometry_error_m = std::hypot(t.x - a.x - o.x, t.y - a.y - o.y);
  for (double s : r.slip_distance_m) p.slip_m += s;
  p.slip_intervals = r.slips.size();
  return p;
}

// Paper Sec. 4: exp1 drives with wheels 1 and 3 only (2 and 4 free): no over-constraint, no
// slip, and the platform ends short of the 40 cm the nominal odometry reports (smaller true
// radii). exp2 position-controls all four wheels: the rolling constraint J x = R theta + s
// (s: slip integral, surface metres) fixes the redundant part n . s = -n^T R theta, so the
// nominal-Jacobian targets theta, which disagree with the true radii R, force a slip.
// Ideal servos (rates imposed exactly) on those targets slip by exactly the geometric bound
// sum |s_i| = |n . s| / |n_i| = 2 |n^T R theta_end| (one wheel slips, monotonically); with
// targets consistent with the true geometry (and no roller ripple, which they do not know) they
// do not slip. The real servos on consistent targets do not slip either, so every slip is the
// fight; on nominal targets their own errors add to it (more slip than the ideal ones).
TEST(Sim, PaperExperimentsShortfallAndOverconstraintSlip) {
  const PaperRun e1 = runPaper("paper-exp1", false);
  EXPECT_EQ(e1.slip_intervals, 0u);
  EXPECT_NEAR(e1.odometry_travel_m, 0.40, 0.001);
  EXPECT_GT(e1.true_travel_m, 0.37);
  EXPECT_LT(e1.true_travel_m, 0.395);

  const PaperRun e2 = runPaper("paper-exp2", false);
  EXPECT_NEAR(e2.odometry_travel_m, 0.4 * std::sqrt(2.0), 0.002);
  EXPECT_GT(e2.slip_intervals, 0u);

  const PaperRun e2c = runPaper("paper-exp2", true);
  EXPECT_EQ(e2c.slip_intervals, 0u);
  EXPECT_LT(e2c.slip_m, 1e-9);

  // Geometric bound of the nominal targets (heading held at 0 by the reference).
  const ScenarioConfig c = makeScenario("paper-exp2", 1);
  const Eigen::Vector3d x_end = c.reference.sample(c.reference.duration_s()).x_world;
  const Eigen::Vector4d theta_end = data::paperJacobianWorld(c.nominal.wheel_radius_m, c.nominal.half_base_m, 0.0) * x_end;
  Eigen::Vector4d R_theta;
  for (Eigen::Index i = 0; i < kWheels; ++i) R_theta(i) = c.plant.wheels[static_cast<size_t>(i)].radius_m * theta_end(i);
  const double bound_m = 2.0 * std::abs(kRedundant.dot(R_theta));
  ASSERT_GT(bound_m, 1e-4);  // the true radii do disagree with the targets

  const PaperRun e2i = runPaper("paper-exp2", false, true, false);
  EXPECT_NEAR(e2i.slip_m, bound_m, 0.02 * bound_m);
  EXPECT_NEAR(std::abs(kRedundant.dot(e2i.s_m)), 0.5 * bound_m, 0.01 * bound_m);
  const PaperRun e2ic = runPaper("paper-exp2", true, true, false);
  EXPECT_EQ(e2ic.slip_intervals, 0u);
  EXPECT_LT(e2ic.slip_m, 1e-9);
  EXPECT_GT(e2.slip_m, 2.0 * e2i.slip_m);  // the servos' own errors add to the fight

  // The finding of docs/simulator.md: one wheel sheds the fight both ways (no alternation
  // between the 1-3 and 2-4 pairs), so the slip moves the pose by no more than its redundant part.
  EXPECT_LE(poseOfSlip(e2.s_m), e2.max_redundant_m + 1e-9);
  // The README's simulator table (seed 1, deterministic): 39.0 cm; 1.2 cm, 3.2 mm of slip in 20 intervals.
  EXPECT_NEAR(e1.true_travel_m, 0.390, 0.001);
  EXPECT_NEAR(e2.odometry_error_m, 0.012, 0.001);
  EXPECT_NEAR(e2.slip_m, 3.2e-3, 0.3e-3);
  EXPECT_EQ(e2.slip_intervals, 20u);
  std::printf("[sim] paper-exp1: true travel %.1f cm, odometry %.1f cm, error %.1f cm (paper: 37.7 cm of 40 cm)\n",
              e1.true_travel_m * 100, e1.odometry_travel_m * 100, e1.odometry_error_m * 100);
  std::printf("[sim] paper-exp2: odometry error %.1f cm after %.1f cm, slip %.1f mm in %zu intervals (paper: 8.8 cm after 56.6 cm)\n",
              e2.odometry_error_m * 100, e2.odometry_travel_m * 100, e2.slip_m * 1e3, e2.slip_intervals);
  std::printf("[sim] paper-exp2: signed slip %.2f %.2f %.2f %.2f mm, max |n.s| %.2f mm, pose effect |J+ s| %.2f mm\n",
              e2.s_m(0) * 1e3, e2.s_m(1) * 1e3, e2.s_m(2) * 1e3, e2.s_m(3) * 1e3, e2.max_redundant_m * 1e3, poseOfSlip(e2.s_m) * 1e3);
  std::printf("[sim] paper-exp2, targets from the true geometry: slip %.2g mm, odometry error %.1f cm\n", e2c.slip_m * 1e3,
              e2c.odometry_error_m * 100);
  std::printf("[sim] paper-exp2, ideal servos (no ripple): slip %.3f mm on nominal targets (bound 2|n^T R theta| = %.3f mm), %.2g mm on true-geometry targets\n",
              e2i.slip_m * 1e3, bound_m * 1e3, e2ic.slip_m * 1e3);
}

}  // namespace
}  // namespace omniloc::sim

namespace omniloc::sim {
namespace {

// Eq. (4) on one wheel that moves a share of the body: a wheel-side inertia J (wheel, rotor
// through the gear, and the body mass m / 2 at the rolling radius: each translation axis is
// driven by one opposite pair, wheels 1-3 along y, 2-4 along x) under the PID, reflected to
// the wheel as K = g^2 eta (kp, kv, ki): J s^3 + g^2 eta (kv s^2 + kp s + ki) = 0. Routh: stable
// iff kv kp g^2 eta > J ki, so ki_crit = g^2 eta kp kv / J (viscous gear and roller drag add
// < 1 % to kv and are left out). The nominal radius: what a servo designer knows.
double loadedWheelInertia(const ScenarioConfig& c) {
  const MotorParams& m = c.plant.motors[0];
  const double r = c.nominal.wheel_radius_m;
  return c.plant.wheels[0].wheel_inertia_kgm2 + m.gear_ratio * m.gear_ratio * m.rotor_inertia_kgm2 +
         0.5 * c.plant.totalMass() * r * r;
}
double criticalIntegralGain(const ScenarioConfig& c) {
  const MotorParams& m = c.plant.motors[0];
  return m.gear_ratio * m.gear_ratio * m.efficiency * c.servo.kp_Nm_per_rad * c.servo.kv_Nms_per_rad /
         loadedWheelInertia(c);
}

// The same one-inertia loop as the simulator runs it (PID from the state at the period's start,
// backward-difference rate, semi-implicit Euler at dt): the smallest ki whose response to a
// 1 mrad offset still exceeds it after 30 s, by bisection.
double discreteCriticalIntegralGain(const ScenarioConfig& c) {
  const MotorParams& m = c.plant.motors[0];
  const double g = m.gear_ratio, dt = c.dt_s, J = loadedWheelInertia(c);
  auto grows = [&](double ki) {
    double theta = 1e-3, omega = 0.0, integral = 0.0, e_prev = 0.0, late = 0.0;
    const int steps = static_cast<int>(std::lround(40.0 / dt));
    for (int k = 0; k < steps; ++k) {
      const double e = -g * theta, de = k == 0 ? 0.0 : (e - e_prev) / dt;
      e_prev = e;
      integral += e * dt;
      const double tau = c.servo.kp_Nm_per_rad * e + c.servo.kv_Nms_per_rad * de + ki * integral;
      omega += dt * g * m.efficiency * tau / J;
      theta += dt * omega;
      if (!(std::abs(theta) < 1.0)) return true;  // diverged (also NaN)
      if (k * dt > 30.0) late = std::max(late, std::abs(theta));
    }
    return late > 1e-3;
  };
  double lo = 1.0, hi = 1e4;
  for (int it = 0; it < 50; ++it) (grows(0.5 * (lo + hi)) ? hi : lo) = 0.5 * (lo + hi);
  return lo;
}

// The servo-tuning sensitivity of docs/simulator.md. Above ki_crit the loaded translation mode
// is unstable in BOTH experiments: a limit cycle (about 7 Hz) bounded by the torque limit. Its
// accelerations move load between opposite wheels through the COM height (m h_c a / 2L). In exp1
// only the y axis oscillates, which moves load between wheels 2 and 4, the free ones:
// the driven wheels 1 and 3 keep their loads and exp1 is unaffected. In exp2 the x oscillation
// unloads wheels 1 and 3 while they carry the y oscillation (and vice versa), they slip in turn
// and odometry is far worse. With the COM on the floor (no load transfer) exp2 is back at exp1's
// level, and ideal servos (no PID) slip only by the geometric bound (the test above).
TEST(Sim, PaperExp2FarWorseAboveCriticalIntegralGain) {
  const ScenarioConfig c = makeScenario("paper-exp2", 1);
  const double ki_crit = criticalIntegralGain(c);
  EXPECT_GT(ki_crit, 2.0 * c.servo.ki_Nm_per_rad_s);  // the default tuning is well inside the stable range
  // Sampling at 1 kHz moves the threshold little (the mode is near 7 Hz).
  const double ki_crit_discrete = discreteCriticalIntegralGain(c);
  EXPECT_NEAR(ki_crit_discrete / ki_crit, 1.0, 0.15);
  auto gain = [](double ki) { return [ki](ScenarioConfig& s) { s.servo.ki_Nm_per_rad_s = ki; }; };
  // Well above and below the threshold (factor 2 and 0.8: away from the onset, not fitted to a result).
  const double ki_hi = 2.0 * ki_crit, ki_lo = 0.8 * ki_crit;
  const PaperRun e1 = runPaper("paper-exp1", false), e2 = runPaper("paper-exp2", false);
  const PaperRun e1h = runPaper("paper-exp1", false, false, true, gain(ki_hi));
  const PaperRun e2h = runPaper("paper-exp2", false, false, true, gain(ki_hi));
  const PaperRun e2l = runPaper("paper-exp2", false, false, true, gain(ki_lo));
  const PaperRun e2flat = runPaper("paper-exp2", false, false, true, [&](ScenarioConfig& s) {
    s.servo.ki_Nm_per_rad_s = ki_hi;
    s.plant.chassis.arm_com_height_m = s.plant.chassis.platform_com_height_m = 0.0;
  });

  // Above: the oscillation swings the free wheels' loads in exp1 (it is there; the start and stop
  // of the default run move them too, by less), not the driven ones'.
  auto range = [](const PaperRun& p, size_t i) { return p.load_max_N[i] - p.load_min_N[i]; };
  EXPECT_GT(range(e1h, 1), 3.0 * range(e1, 1));
  EXPECT_LT(range(e1h, 0), 2.0);
  EXPECT_LT(std::abs(e1h.odometry_error_m - e1.odometry_error_m), 0.1 * e1.odometry_error_m);
  EXPECT_GT(e2h.odometry_error_m, 3.0 * e1h.odometry_error_m);  // "far worse"
  EXPECT_GT(range(e2h, 0), 3.0 * range(e2, 0));  // driven wheel 1 unloaded in turn
  // The slip walks the pose: its range part J^+ s exceeds the redundant part the servos bound.
  EXPECT_GT(poseOfSlip(e2h.s_m), 5.0 * e2h.max_redundant_m);
  // Not an artefact of the plant's 1 ms integration step: 10 plant sub-steps per servo period.
  auto fine = [&](ScenarioConfig& s) {
    s.servo.ki_Nm_per_rad_s = ki_hi;
    s.physics_substeps = 10;
  };
  const PaperRun e1f = runPaper("paper-exp1", false, false, true, fine), e2f = runPaper("paper-exp2", false, false, true, fine);
  EXPECT_GT(e2f.odometry_error_m, 3.0 * e1f.odometry_error_m);
  // Without load transfer the same gains leave exp2 at exp1's level.
  EXPECT_LT(e2flat.odometry_error_m, 1.5 * e1.odometry_error_m);
  // Below: exp2 stays at exp1's level and its slip within the redundant part (no walk).
  EXPECT_LT(e2l.odometry_error_m, 1.5 * e1.odometry_error_m);
  EXPECT_LE(poseOfSlip(e2l.s_m), e2l.max_redundant_m + 1e-9);
  // The README's figures: ki_crit 72.8, at 2 ki_crit (145.5) exp1 1.00 cm, exp2 5.67 cm with 191 intervals.
  EXPECT_NEAR(ki_crit, 72.8, 0.05);
  EXPECT_NEAR(e1h.odometry_error_m, 0.0100, 0.0002);
  EXPECT_NEAR(e2h.odometry_error_m, 0.0567, 0.003);
  EXPECT_NEAR(static_cast<double>(e2h.slip_intervals), 191.0, 20.0);

  std::printf("[sim] servo sensitivity: ki_crit = g^2 eta kp kv / J = %.1f N m/(rad s), discrete 1 kHz loop %.1f (default ki %.0f)\n",
              ki_crit, ki_crit_discrete, c.servo.ki_Nm_per_rad_s);
  std::printf("[sim]   ki %5.1f: exp1 error %.2f cm, exp2 error %.2f cm (paper: 2.3 cm, 8.8 cm)\n", c.servo.ki_Nm_per_rad_s,
              e1.odometry_error_m * 100, e2.odometry_error_m * 100);
  std::printf("[sim]   ki %5.1f (0.8 ki_crit): exp2 error %.2f cm, slip %.1f mm, |J+ s| %.2f mm, max |n.s| %.2f mm\n", ki_lo,
              e2l.odometry_error_m * 100, e2l.slip_m * 1e3, poseOfSlip(e2l.s_m) * 1e3, e2l.max_redundant_m * 1e3);
  std::printf("[sim]   ki %5.1f (2 ki_crit): exp1 error %.2f cm, exp2 error %.2f cm (paper: 2.3 cm, 8.8 cm); exp2 slip %.1f mm in %zu intervals, |J+ s| %.1f mm, max |n.s| %.2f mm\n",
              ki_hi, e1h.odometry_error_m * 100, e2h.odometry_error_m * 100, e2h.slip_m * 1e3, e2h.slip_intervals,
              poseOfSlip(e2h.s_m) * 1e3, e2h.max_redundant_m * 1e3);
  std::printf("[sim]   load range wheel 1 / wheel 2: exp1 %.0f-%.0f / %.0f-%.0f N, exp2 %.0f-%.0f / %.0f-%.0f N; exp2 with COM height 0: %.2f cm\n",
              e1h.load_min_N[0], e1h.load_max_N[0], e1h.load_min_N[1], e1h.load_max_N[1], e2h.load_min_N[0], e2h.load_max_N[0],
              e2h.load_min_N[1], e2h.load_max_N[1], e2flat.odometry_error_m * 100);
  std::printf("[sim]   ki %5.1f, 10 plant sub-steps per 1 ms: exp1 error %.2f cm, exp2 error %.2f cm\n", ki_hi,
              e1f.odometry_error_m * 100, e2f.odometry_error_m * 100);
  for (double f : {0.5, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0, 3.0}) {
    const PaperRun a = runPaper("paper-exp1", false, false, true, gain(f * ki_crit));
    const PaperRun b = runPaper("paper-exp2", false, false, true, gain(f * ki_crit));
    std::printf("[sim]   sweep ki %5.1f (%.1f ki_crit): exp1 %.2f cm / %zu slip intervals, exp2 %.2f cm / %zu\n", f * ki_crit, f,
                a.odometry_error_m * 100, a.slip_intervals, b.odometry_error_m * 100, b.slip_intervals);
  }
}

}  // namespace
}  // namespace omniloc::sim
