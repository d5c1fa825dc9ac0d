#include <omniloc/sim/simulator.h>

#include <fmt/format.h>

#include "commands.h"

namespace omniloc::apps {

Command addSimCommand(CLI::App& app) {
  std::string scenarios;
  std::vector<std::string> names;
  for (const sim::ScenarioInfo& s : sim::scenarioCatalogue()) {
    scenarios += fmt::format("  {:<13} {}\n", s.name, s.summary);
    names.emplace_back(s.name);
  }
  CLI::App* cmd = app.add_subcommand(
      "sim",
      "Simulate the paper's four-omni-wheel platform (15 kg + 30 kg arm, 20 cm wheels, 500 mm\n"
      "wide; suspension, Coulomb friction with slip, DC motors with the Eq. (4) PID at 1 kHz,\n"
      "encoders with wrap and jitter) and write a dataset folder (docs/dataset.md) plus\n"
      "truth.json (true radii, half base, camera offset, slip intervals, occlusions, dropped\n"
      "frames). Scenarios:\n" + scenarios +
      "--config FILE holds `key: value` lines overriding the scenario:\n" + sim::configKeysHelp() +
      "Example: omniloc sim --scenario paper-exp2 --out sim/exp2 --seed 3 --no-video");
  auto scenario = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto seed = std::make_shared<uint64_t>(1);
  auto duration = std::make_shared<double>(0.0);
  auto config = std::make_shared<std::string>();
  auto no_video = std::make_shared<bool>(false);
  cmd->add_option("--scenario", *scenario, "Scenario name (listed above)")->required()->check(CLI::IsMember(names));
  cmd->add_option("--out", *out, "Output folder (created if needed)")->required();
  cmd->add_option("--seed", *seed, "Random seed (encoder start values, jitter, drops, random paths)")->capture_default_str();
  cmd->add_option("--duration", *duration, "Simulated time [s]; default: the scenario's motion + 1 s")
      ->check(CLI::Range(0.001, 86400.0));
  cmd->add_option("--config", *config, "Parameter overrides (key: value lines)")->check(CLI::ExistingFile);
  cmd->add_flag("--no-video", *no_video, "Skip video.mkv and camera.yaml (fast)");
  return {cmd, [=]() {
    sim::ScenarioConfig c = sim::makeScenario(*scenario, *seed);
    if (!config->empty()) sim::applyConfigFile(c, *config);
    if (*duration > 0) c.duration_s = *duration;
    const sim::SimResult r = sim::simulate(c);
    sim::writeDataset(c, r, *out);
    if (!*no_video) sim::writeVideo(c, r, *out, true);
    fmt::print("wrote {} ({} {:.1f} s: {} encoder samples, {} frames, {} dropped, {} slip intervals)\n", *out,
               c.name, r.duration_s, r.encoders.size(), r.frames.size(), r.dropped_frames.size(), r.slips.size());
    return 0;
  }};
}

}  // namespace omniloc::apps
