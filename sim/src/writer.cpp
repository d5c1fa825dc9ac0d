#include <omniloc/data/encoders.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/sim/simulator.h>

#include <fstream>

#include <nlohmann/json.hpp>

namespace omniloc::sim {
namespace {
nlohmann::json intervals(const std::vector<Interval>& list) {
  nlohmann::json a = nlohmann::json::array();
  for (const Interval& i : list) a.push_back({i.t_start_s, i.t_end_s, i.index});
  return a;
}
template <typename A>
nlohmann::json array(const A& values) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& v : values) a.push_back(v);
  return a;
}
}  // namespace

std::string truthJson(const ScenarioConfig& c, const SimResult& r) {
  nlohmann::json j;
  j["scenario"] = c.name;
  j["seed"] = c.seed;
  j["duration_s"] = r.duration_s;
  WheelArray radii{};
  for (size_t i = 0; i < kWheels; ++i) radii[i] = c.plant.wheels[i].radius_m;
  j["wheel_radii_m"] = array(radii);
  j["half_base_m"] = c.plant.half_base_m;
  j["camera_time_offset_s"] = c.camera.time_offset_s;
  j["mu_static"] = c.plant.friction.mu_static;
  j["mu_kinetic"] = c.plant.friction.mu_kinetic;
  j["arm_com_body_m"] = {c.plant.chassis.arm_com_body_m.x(), c.plant.chassis.arm_com_body_m.y()};
  nlohmann::json moves = nlohmann::json::array();
  for (const ArmMove& m : c.arm_moves) moves.push_back({m.t_start_s, m.t_end_s, m.arm_com_body_m.x(), m.arm_com_body_m.y()});
  j["arm_moves"] = moves;  // [t_start, t_end, x, y]
  WheelArray floor{};
  for (size_t i = 0; i < kWheels; ++i) floor[i] = c.plant.wheels[i].floor_height_m;
  j["floor_heights_m"] = array(floor);
  j["static_normal_loads_N"] = array(normalLoads(c.plant, Eigen::Vector2d::Zero()));
  j["mean_normal_loads_N"] = array(r.mean_normal_load_N);
  j["ideal_servos"] = c.servo.ideal;
  j["powered_wheels"] = array(c.servo.powered);
  j["encoder_start_counts"] = array(r.start_counts);
  nlohmann::json patches = nlohmann::json::array();
  for (const FrictionPatch& p : c.plant.friction.patches)
    patches.push_back({p.centre_world_m.x(), p.centre_world_m.y(), p.radius_m, p.mu_static, p.mu_kinetic});
  j["friction_patches"] = patches;  // [x, y, radius, mu_static, mu_kinetic], world [m]
  j["slip_threshold_mps"] = c.plant.friction.slip_threshold_mps;
  j["slip_intervals"] = intervals(r.slips);  // [t_start, t_end, wheel 1..4], encoder clock
  // What an encoder test can see (SlipTruthParams in simulator.h), same format.
  j["detectable_slip_intervals"] = intervals(r.detectable_slips);
  j["detectable_slip"] = {{"window_s", c.slip_truth.window_s},
                          {"radius_tolerance", c.slip_truth.radius_tolerance},
                          {"false_alarms_per_hour", c.slip_truth.false_alarms_per_hour},
                          {"rule", "slipping and |n_i| |int u_i dt| / r over the window centred at t > z* sqrt(q^2/6 + "
                                   "sigma_r^2 sum_j n_j^2 Theta_j^2); gaps shorter than a window merged"}};
  j["slip_distance_m"] = array(r.slip_distance_m);
  j["occlusions"] = intervals(r.occlusions);  // [t_start, t_end, LED 1..3], encoder clock
  j["dropped_frames"] = array(r.dropped_frames);
  return j.dump(2) + "\n";
}

void writeDataset(const ScenarioConfig& c, const SimResult& r, const std::filesystem::path& out) {
  std::filesystem::create_directories(out);
  data::writePlatform(c.nominal, out / "platform.yaml");
  data::writeEncoders(r.encoders, out / "encoders.csv");
  data::writeFrames(r.frames, out / "frames.csv");
  data::writeTum(r.groundtruth, out / "groundtruth.tum");
  std::ofstream(out / "truth.json") << truthJson(c, r);
}

}  // namespace omniloc::sim
