// omniloc control: the controller closed around odometry / fused / true poses in the simulator.
#include <omniloc/data/encoders.h>
#include <omniloc/sim/closed_loop.h>

#include <array>
#include <cmath>
#include <map>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <gtest/gtest.h>

namespace omniloc::sim {
namespace {

using controller::Allocation;
using controller::StopReason;

// "square+arm-offset": the square with the arm's centre of mass at (0.15, 0.10) m (the platform's
// 10 cm ahead, 6.7 cm left: wheel 3 carries 22 N of 441 N), scripts/arm-offset.cfg.
ClosedLoopResult run(const std::string& scenario, Feedback feedback, ControlLaw law = ControlLaw::kPosition,
                     Allocation allocation = Allocation::kLeastNorm, ClosedLoopConfig cfg = {}) {
  cfg.feedback = feedback;
  cfg.law = law;
  cfg.allocation = allocation;
  const bool arm = scenario == "square+arm-offset";
  ScenarioConfig sc = makeScenario(arm ? "square" : scenario, 1);
  if (arm) sc.plant.chassis.arm_com_body_m = Eigen::Vector2d(0.15, 0.10);
  return runClosedLoop(sc, cfg);
}

double finalSpeed(const ClosedLoopResult& r) {
  const auto& T = r.sim.truth_1khz.T_world_body;
  const size_t n = T.size();
  return std::hypot(T[n - 1].x - T[n - 11].x, T[n - 1].y - T[n - 11].y) / 0.01;
}

// Paper Sec. 4 in closed loop (position control, Eq. (3)-(4)): on nominal odometry the
// platform ends where the wrong radii put it (about 1 cm off, like the open-loop servos), on
// the fused pose within 0.06 mm of the 40 cm target.
TEST(ControlLoop, PaperExperimentsFusedFeedbackReachesTarget) {
  for (const char* name : {"paper-exp1", "paper-exp2"}) {
    const ClosedLoopResult odo = run(name, Feedback::kOdometry);
    const ClosedLoopResult fused = run(name, Feedback::kFused);
    const ClosedLoopResult truth = run(name, Feedback::kTruth);
    EXPECT_EQ(odo.stop, StopReason::kNone) << name;
    EXPECT_EQ(fused.stop, StopReason::kNone) << name;
    // Measured: fused 0.034 / 0.045 mm, truth below 1 um, odometry 9.99 / 11.93 mm.
    EXPECT_LT(fused.final_error.head<2>().norm(), 0.06e-3) << name;
    EXPECT_LT(truth.final_error.head<2>().norm(), 1e-6) << name;
    EXPECT_GT(odo.final_error.head<2>().norm(), 8e-3) << name;  // nominal radii 2 % too large
    EXPECT_LT(odo.final_error.head<2>().norm(), 15e-3) << name;
    std::printf("[control] %s final position error: odometry %.3f mm, fused %.4f mm, truth %.5f mm\n", name,
                odo.final_error.head<2>().norm() * 1e3, fused.final_error.head<2>().norm() * 1e3,
                truth.final_error.head<2>().norm() * 1e3);
  }
}

// Why `omniloc control`'s outputs are compared byte for byte, not within 1e-12 (issue 17): the
// fused closed loop amplifies a rounding-level change. The platform mass changed by one part in
// 1e15 moves the true path by 6e-16 m on odometry feedback, and by 7e-6 m on fused feedback.
TEST(ControlLoop, ClosedLoopAmplifiesRoundingLevelChanges) {
  for (Feedback feedback : {Feedback::kOdometry, Feedback::kFused}) {
    ClosedLoopConfig cfg;
    cfg.feedback = feedback;
    cfg.camera.render_and_track = false;
    const ScenarioConfig sc = makeScenario("paper-exp2", 1);
    ScenarioConfig perturbed = sc;
    perturbed.plant.chassis.platform_mass_kg *= 1 + 1e-15;
    const ClosedLoopResult a = runClosedLoop(sc, cfg), b = runClosedLoop(perturbed, cfg);
    ASSERT_EQ(a.control.size(), b.control.size());
    double est = 0, truth = 0;
    for (size_t k = 0; k < a.control.size(); ++k) {
      est = std::max(est, (a.control[k].x_est - b.control[k].x_est).head<2>().norm());
      truth = std::max(truth, (a.control[k].x_true - b.control[k].x_true).head<2>().norm());
    }
    size_t first = a.control.size();
    for (size_t k = 0; k < a.control.size() && first == a.control.size(); ++k)
      if ((a.control[k].x_est - b.control[k].x_est).norm() > 1e-12) first = k;
    std::printf("[control] %s feedback, mass x (1 + 1e-15): estimate moves up to %.3g m, true path %.3g m; "
                "estimates part by 1e-12 m at t = %.3f s\n",
                std::string(feedbackName(feedback)).c_str(), est, truth,
                first < a.control.size() ? a.control[first].t_s : -1.0);
    // Measured: odometry 0 / 5.9e-16 m (the continuous loop stays at rounding level); fused
    // 2.2e-5 / 7.4e-6 m.
    if (feedback == Feedback::kOdometry) EXPECT_LT(truth, 1e-12);
    else EXPECT_GT(truth, 1e-7);
  }
}

// Camera dropout from t = 3 s on the square: the fused estimate falls back to odometry (the
// motion goes on), its uncertainty grows with the distance driven, and the supervisor stops
// the platform once sigma_xy exceeds 1 cm; the wheels then brake it to rest.
TEST(ControlLoop, CameraDropoutFallsBackToOdometryThenStopsSafely) {
  ClosedLoopConfig cfg;
  cfg.camera.outages.push_back({3.0, 1e9, 0});
  const ClosedLoopResult r = run("square", Feedback::kFused, ControlLaw::kPosition, Allocation::kLeastNorm, cfg);
  ASSERT_EQ(r.stop, StopReason::kUncertain);
  std::printf("[control] camera lost at 3.0 s: stopped (uncertain) at %.3f s\n", r.t_stop_s);
  EXPECT_GT(r.t_stop_s, 3.5);   // kept driving on odometry
  EXPECT_LT(r.t_stop_s, 10.0);  // the square takes 17 s
  EXPECT_LT(finalSpeed(r), 1e-3);
  // The platform was moving when it stopped and came to rest within 10 cm.
  const auto& T = r.sim.truth_1khz.T_world_body;
  const size_t k = static_cast<size_t>(std::llround(r.t_stop_s / 1e-3));
  ASSERT_LT(k, T.size());
  EXPECT_LT(std::hypot(T.back().x - T[k].x, T.back().y - T[k].y), 0.10);
  bool stopped_row = false;
  for (const ControlSample& s : r.control) stopped_row = stopped_row || s.stopped;
  EXPECT_TRUE(stopped_row);
  // Without the dropout the same run completes.
  EXPECT_EQ(run("square", Feedback::kFused).stop, StopReason::kNone);
}

// Encoder data stop arriving at t = 2 s (exp2 in motion): the fused estimate stops advancing
// and the watchdog stops the platform max_age_s later.
TEST(ControlLoop, WatchdogStopsOnStaleEstimate) {
  ClosedLoopConfig cfg;
  cfg.encoder_outages.push_back({2.0, 3.0, 0});
  const ClosedLoopResult r = run("paper-exp2", Feedback::kFused, ControlLaw::kPosition, Allocation::kLeastNorm, cfg);
  ASSERT_EQ(r.stop, StopReason::kStale);
  EXPECT_NEAR(r.t_stop_s, 2.0 + cfg.limits.max_age_s, 0.002);
  EXPECT_LT(finalSpeed(r), 1e-3);
}

struct AllocationRow {
  double slip_time_s, peak_utilisation, rms_tracking_m, final_error_m;
};

std::vector<AllocationRow> allocationRows(const std::string& name, controller::ForceLimit limit,
                                          double max_utilisation = ClosedLoopConfig{}.max_utilisation) {
  std::vector<AllocationRow> rows;
  ClosedLoopConfig cfg;
  cfg.force_limit = limit;
  cfg.max_utilisation = max_utilisation;
  for (Allocation a : {Allocation::kLeastNorm, Allocation::kPaper, Allocation::kMinMax}) {
    const ClosedLoopResult r = run(name, Feedback::kFused, ControlLaw::kTorque, a, cfg);
    rows.push_back({r.slip_time_s, r.peak_utilisation, r.rms_tracking_error_m, r.final_error.head<2>().norm()});
    std::printf("[control] %s %s %s: slip time %.3f s, peak friction utilisation %.3f (planned %.3f), "
                "tracking rms %.2f mm, final error %.2f mm\n",
                name.c_str(), std::string(controller::forceLimitName(limit)).c_str(),
                std::string(controller::allocationName(a)).c_str(), r.slip_time_s, r.peak_utilisation,
                r.peak_planned_utilisation, r.rms_tracking_error_m * 1e3, r.final_error.head<2>().norm() * 1e3);
  }
  return rows;
}

// Torque control (Eq. (6) + (11)) on fused feedback, traction limit 0.9 of the predicted
// capacity, the force it admits shared by the allocations (decided from least-norm): no
// allocation slips (slip without the limit: WithoutTractionLimitMinMaxSlipsLess), and min-max
// never reaches a higher peak TRUE friction utilisation than
// least-norm, on all three (1e-9: rounding of the plant's traction), and far lower with the
// offset centre of mass. On the flat floors the paper's criterion collapses to least-norm
// (statics: equal diagonal load sums), so those runs are identical; on the uneven floor it acts.
TEST(ControlLoop, MinMaxAllocationNeverWorseThanLeastNorm) {
  for (const char* name : {"uneven-floor", "slippery", "square+arm-offset"}) {
    const std::vector<AllocationRow> rows = allocationRows(name, controller::ForceLimit::kShared);
    const std::string n = name;
    if (n != "uneven-floor") {
      EXPECT_EQ(rows[1].peak_utilisation, rows[0].peak_utilisation) << name;
    } else {
      EXPECT_GT(rows[1].peak_utilisation, rows[0].peak_utilisation + 0.1);  // the paper's alpha acts
    }
    for (const AllocationRow& r : rows) EXPECT_EQ(r.slip_time_s, 0.0) << name;  // the limit holds (slip: below)
    // The README's table (seed 1): peak true utilisation least-norm / paper / min-max.
    const std::map<std::string, std::array<double, 3>> readme = {
        {"uneven-floor", {0.301, 0.744, 0.236}}, {"slippery", {0.844, 0.844, 0.843}}, {"square+arm-offset", {0.602, 0.602, 0.318}}};
    for (size_t a = 0; a < 3; ++a) EXPECT_NEAR(rows[a].peak_utilisation, readme.at(n)[a], 0.005) << name << " " << a;
    EXPECT_LE(rows[2].peak_utilisation, rows[0].peak_utilisation + 1e-9) << name;
    if (n == "square+arm-offset") {
      EXPECT_LT(rows[2].peak_utilisation, 0.6 * rows[0].peak_utilisation);
    }
  }
}

// The second experiment: each allocation's own force within the limit. On `slippery` the limit
// binds and min-max, with the lower peak for a given force, delivers more force at the same
// margin: it tracks the aggressive reference better than least-norm, without slipping longer.
TEST(ControlLoop, PerAllocationLimitLetsMinMaxDeliverMoreForce) {
  const std::vector<AllocationRow> rows = allocationRows("slippery", controller::ForceLimit::kPerAllocation);
  EXPECT_LT(rows[2].rms_tracking_m, rows[0].rms_tracking_m - 4e-3);  // 327.54 against 332.69 mm
  EXPECT_NEAR(rows[2].rms_tracking_m, 0.3275, 0.001);                  // README: 327.5 against 332.7 mm rms
  EXPECT_NEAR(rows[0].rms_tracking_m, 0.3327, 0.001);
  EXPECT_NEAR(rows[2].final_error_m, 0.0197, 0.001);                   // final 19.7 against 24.2 mm
  EXPECT_NEAR(rows[0].final_error_m, 0.0242, 0.001);
  EXPECT_NEAR(rows[2].peak_utilisation, 0.893, 0.005);
  for (const AllocationRow& r : rows) EXPECT_EQ(r.slip_time_s, 0.0);
}

// Without the traction limit the force command exceeds what the floor holds and the wheels
// slip (with it, every run above slips 0 s): there the allocation decides how long. Measured:
// slippery 10.596 s least-norm and paper, 10.403 s min-max; square+arm-offset 0.012 s and 0.
TEST(ControlLoop, WithoutTractionLimitMinMaxSlipsLess) {
  const std::vector<AllocationRow> slippery = allocationRows("slippery", controller::ForceLimit::kShared, 0.0);
  EXPECT_GT(slippery[0].slip_time_s, 10.0);
  EXPECT_EQ(slippery[1].slip_time_s, slippery[0].slip_time_s);  // flat floor: paper = least-norm
  EXPECT_LT(slippery[2].slip_time_s, slippery[0].slip_time_s - 0.15);
  const std::vector<AllocationRow> arm = allocationRows("square+arm-offset", controller::ForceLimit::kShared, 0.0);
  EXPECT_GT(arm[0].slip_time_s, 0.008);
  EXPECT_EQ(arm[2].slip_time_s, 0.0);
}

std::filesystem::path tempDir() {
  return std::filesystem::temp_directory_path() / ("omniloc-control-" + std::to_string(std::random_device{}()));
}

int runCli(const std::string& args) { return std::system((std::string(OMNILOC_BINARY) + " " + args + " > /dev/null 2>&1").c_str()); }

size_t lines(const std::filesystem::path& p) {
  std::ifstream f(p);
  size_t n = 0;
  for (std::string l; std::getline(f, l);) ++n;
  return n;
}

TEST(ControlLoop, CommandWritesDatasetAndControlCsv) {
  const auto dir = tempDir();
  ASSERT_EQ(runCli("control --scenario paper-exp1 --feedback fused --out " + dir.string()), 0);
  for (const char* f : {"platform.yaml", "encoders.csv", "frames.csv", "groundtruth.tum", "truth.json", "control.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / f)) << f;
  const data::EncoderLog log = data::readEncoders(dir / "encoders.csv");
  EXPECT_EQ(lines(dir / "control.csv"), log.size() + 1);  // header + one row per encoder sample
  EXPECT_NE(runCli("control --scenario paper-exp1 --allocation minmax --out " + dir.string()), 0);  // needs --law torque
  EXPECT_NE(runCli("control --scenario paper-exp1 --feedback gps --out " + dir.string()), 0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace omniloc::sim
