#include <omniloc/odometry/slip.h>

#include <map>

#include "commands.h"

namespace omniloc::apps {

void addSlipFlags(CLI::App* cmd, odometry::SlipOptions& slip) {
  static const std::map<std::string, odometry::SlipNoise> kinds{{"learned", odometry::SlipNoise::learned},
                                                                {"nominal", odometry::SlipNoise::nominal}};
  cmd->add_option("--slip-noise", slip.noise,
                  "Residual noise model of the slip test (odometry/slip.h): learned = fitted on the recording\n"
                  "(a bias per wheel and direction, the noise as a function of speed; robust to its slips);\n"
                  "nominal = encoder quantisation plus --radius-tolerance (docs/slip-real.md: what each flags on real robots)")
      ->transform(CLI::CheckedTransformer(kinds).description(""))
      ->type_name("learned|nominal")
      ->default_str("nominal");
  cmd->add_option("--radius-tolerance", slip.radius_tolerance,
                  "1-sigma relative wheel radius uncertainty (nominal noise model)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--slip-window", slip.window_s, "Chi-square test window [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--false-alarms-per-hour", slip.false_alarms_per_hour,
                  "Slip-free false alarm rate that sets the test threshold")
      ->capture_default_str()->check(CLI::PositiveNumber);
}

}  // namespace omniloc::apps
