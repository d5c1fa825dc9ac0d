#include <omniloc/odometry/slip.h>

#include <map>

#include "commands.h"

namespace omniloc::apps {

void addSlipTestFlags(CLI::App* cmd, odometry::SlipOptions& slip) {
  static const std::map<std::string, odometry::SlipNoise> kinds{{"learned", odometry::SlipNoise::learned},
                                                                {"nominal", odometry::SlipNoise::nominal},
                                                                {"auto", odometry::SlipNoise::automatic}};
  cmd->add_option("--slip-noise", slip.noise,
                  "Residual noise model of the slip test (odometry/slip.h): learned = fitted on the recording\n"
                  "(a bias per wheel and direction, the noise as a function of speed; robust to its slips);\n"
                  "nominal = encoder quantisation plus --radius-tolerance; auto = nominal while it holds on the\n"
                  "recording, learned where the nominal test would false-alarm at more than ten times\n"
                  "--false-alarms-per-hour (real robots; the log says which; docs/slip-real.md)")
      ->transform(CLI::CheckedTransformer(kinds).description(""))
      ->type_name("auto|learned|nominal")
      ->default_str("auto");
  cmd->add_option("--radius-tolerance", slip.radius_tolerance,
                  "1-sigma relative wheel radius uncertainty (nominal noise model)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--slip-window", slip.window_s, "Chi-square test window [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--false-alarms-per-hour", slip.false_alarms_per_hour,
                  "Slip-free false alarm rate that sets the test threshold")
      ->capture_default_str()->check(CLI::PositiveNumber);
}

void addSlipFlags(CLI::App* cmd, odometry::SlipOptions& slip) {
  addSlipTestFlags(cmd, slip);
  static const std::map<std::string, odometry::SlipOptions> evidence{
      {"smoothness", odometry::SlipOptions{}},
      {"models", odometry::SlipOptions::withSlipModels()},
      {"inertia", odometry::SlipOptions::withInertia()}};
  cmd->add_option_function<std::string>(
         "--slip-attribution",
         [&slip](const std::string& name) { slip = slip.withAttributionOf(evidence.at(name)); },
         "Evidence that names the slipping wheel (odometry/slip.h, docs/slip-real.md): smoothness = the\n"
         "wheel rates' leave-one-out roughness (calibrated on spins, skids and creeps of any timing); models =\n"
         "plus explicit loss and burst models; inertia = a wheel that lost traction does not follow the body's\n"
         "acceleration (fitted on the physics simulator's traction losses; often wrong on slips that ignore it)")
      ->check(CLI::IsMember({"smoothness", "models", "inertia"}).description(""))
      ->type_name("smoothness|models|inertia")
      ->default_str("smoothness");
}

}  // namespace omniloc::apps
