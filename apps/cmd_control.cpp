#include <omniloc/controller/torque_control.h>
#include <omniloc/sim/closed_loop.h>

#include <fmt/format.h>

#include "commands.h"

namespace omniloc::apps {

Command addControlCommand(CLI::App& app) {
  std::vector<std::string> names;
  for (const sim::ScenarioInfo& s : sim::scenarioCatalogue()) names.emplace_back(s.name);
  CLI::App* cmd = app.add_subcommand(
      "control",
      "Run the controller in the simulator, closed around the chosen pose estimate (1 kHz), and\n"
      "write the dataset folder of `omniloc sim` plus control.csv (reference, estimate, truth,\n"
      "motor torques, stop flag). Laws: position = Eq. (3)-(4) per-wheel PID on the pose error;\n"
      "torque = Eq. (6) force command and the chosen allocation of Eq. (11). Camera poses come from\n"
      "a measurement model (0.3 mm / 0.3 mrad noise, 60 ms latency, the scenario's drops and\n"
      "occlusions) or, with --camera track, from rendering each frame and running the LED tracker.\n"
      "On a stale, uncertain or invalid estimate the platform stops and brakes on its encoders.\n"
      "See docs/controller.md.\n"
      "Example: omniloc control --scenario paper-exp2 --feedback fused --out ctl/exp2");
  auto scenario = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto feedback = std::make_shared<std::string>("fused");
  auto allocation = std::make_shared<std::string>("least-norm");
  auto law = std::make_shared<std::string>("position");
  auto seed = std::make_shared<uint64_t>(1);
  auto duration = std::make_shared<double>(0.0);
  auto config = std::make_shared<std::string>();
  auto video = std::make_shared<bool>(false);
  auto camera = std::make_shared<std::string>("track");
  auto max_util = std::make_shared<double>(0.9);
  auto force_limit = std::make_shared<std::string>("shared");
  cmd->add_option("--scenario", *scenario, "Scenario name (omniloc sim --help)")->required()->check(CLI::IsMember(names));
  cmd->add_option("--out", *out, "Output folder (created if needed)")->required();
  cmd->add_option("--feedback", *feedback, "Pose estimate the controller closes around")
      ->check(CLI::IsMember({"odometry", "camera", "fused", "truth"}))->capture_default_str();
  cmd->add_option("--law", *law, "Control law")->check(CLI::IsMember({"position", "torque"}))->capture_default_str();
  cmd->add_option("--allocation", *allocation, "Torque allocation (torque law only)")
      ->check(CLI::IsMember({"least-norm", "paper", "minmax"}))->capture_default_str();
  cmd->add_option("--seed", *seed, "Random seed")->capture_default_str();
  cmd->add_option("--duration", *duration, "Simulated time [s]; default: the scenario's motion + 1 s")
      ->check(CLI::Range(0.001, 86400.0));
  cmd->add_option("--config", *config, "Scenario overrides (omniloc sim --help)")->check(CLI::ExistingFile);
  cmd->add_option("--camera", *camera,
                  "Camera poses: model (true pose + 0.3 mm / 0.3 mrad noise) or track (render each frame, "
                  "run the LED tracker)")
      ->check(CLI::IsMember({"model", "track"}))->capture_default_str();
  cmd->add_option("--max-utilisation", *max_util,
                  "Torque law: traction limit on the predicted peak friction utilisation (0 = off)")
      ->check(CLI::Range(0.0, 1.0))->capture_default_str();
  cmd->add_option("--force-limit", *force_limit,
                  "Torque law, when the traction limit binds: shared = the force least-norm can deliver within "
                  "the limit, the same for every allocation (they compare at equal force); per-allocation = each "
                  "allocation's own largest force within the limit (min-max then delivers more)")
      ->check(CLI::IsMember({"shared", "per-allocation"}))->capture_default_str();
  cmd->add_flag("--video", *video, "Also render video.mkv and camera.yaml");
  return {cmd, [=]() {
    sim::ScenarioConfig c = sim::makeScenario(*scenario, *seed);
    if (!config->empty()) sim::applyConfigFile(c, *config);
    if (*duration > 0) c.duration_s = *duration;
    sim::ClosedLoopConfig cl;
    cl.feedback = sim::parseFeedback(*feedback);
    cl.law = sim::parseControlLaw(*law);
    cl.allocation = controller::parseAllocation(*allocation);
    cl.camera.render_and_track = *camera == "track";
    cl.max_utilisation = *max_util;
    cl.force_limit = controller::parseForceLimit(*force_limit);
    if (cl.law == sim::ControlLaw::kPosition && cl.allocation != controller::Allocation::kLeastNorm)
      throw std::invalid_argument("--allocation " + *allocation + " needs --law torque");
    const sim::ClosedLoopResult r = sim::runClosedLoop(c, cl);
    sim::writeDataset(c, r.sim, *out);
    sim::writeControlCsv(r, std::filesystem::path(*out) / "control.csv");
    if (*video) sim::writeVideo(c, r.sim, *out, true);
    fmt::print("wrote {} ({} {:.1f} s, feedback {}, law {}{}): final error {:.2f} mm, {:.2f} mrad; slip time {:.3f} s, "
               "peak friction utilisation {:.3f} (planned {:.3f}); tracking error rms {:.2f} mm, max {:.2f} mm; "
               "{} camera poses{}{}\n",
               *out, c.name, r.sim.duration_s, *feedback, *law, cl.law == sim::ControlLaw::kTorque ? ", allocation " + *allocation : "",
               r.final_error.head<2>().norm() * 1e3, r.final_error.z() * 1e3, r.slip_time_s, r.peak_utilisation,
               r.peak_planned_utilisation, r.rms_tracking_error_m * 1e3, r.max_tracking_error_m * 1e3,
               r.camera_poses, cl.camera.render_and_track ? fmt::format(" ({} tracked frames without a pose)", r.tracker_failures) : "",
               r.stop == controller::StopReason::kNone
                   ? ""
                   : fmt::format("; STOPPED ({}) at {:.3f} s", controller::stopReasonName(r.stop), r.t_stop_s));
    return 0;
  }};
}

}  // namespace omniloc::apps
