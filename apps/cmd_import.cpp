#include <omniloc/data/optiodom.h>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {

Command addImportCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("import", "Convert recordings of other tools into dataset folders");
  cmd->require_subcommand(1);
  CLI::App* opti = cmd->add_subcommand(
      "optiodom",
      "Import runs of the OptiOdom data set (Sousa et al. 2022): CSV rows t,x,y,theta,odo_1..odo_N\n"
      "at the robot's cycle rate. omni4 (4 wheels): odo_i in wheel revolutions per cycle (11520\n"
      "counts each); omni3 (3 wheels): odo_i in encoder ticks, ngear * encRes per wheel revolution\n"
      "(metadata). Writes OUT/run-01, OUT/run-02, ... with platform.yaml (the authors' kinematic\n"
      "model as a general wheel layout), encoders.csv (cumulative counts) and groundtruth.tum\n"
      "(motion capture). The runs of one call share the metadata (one session).\n"
      "Example: omniloc import optiodom data/examples/optiodom-omni4-square/*_run-0*.csv \\\n"
      "           --metadata data/examples/optiodom-omni4-square/080920201205_metadata.csv --out runs");
  auto runs = std::make_shared<std::vector<std::string>>();
  auto metadata = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  opti->add_option("RUN.csv", *runs, "Run files, imported in the order given")->required()->check(CLI::ExistingFile);
  opti->add_option("--metadata", *metadata, "The session's *_metadata.csv (type, ngear, encRes, lengths Li, wheel diameters Di)")
      ->required()->check(CLI::ExistingFile);
  opti->add_option("--out", *out, "Output folder (created if needed)")->required();
  return {opti, [=]() {
    std::vector<std::filesystem::path> paths(runs->begin(), runs->end());
    const auto written = data::importOptiOdom(paths, *metadata, *out);
    for (size_t i = 0; i < written.size(); ++i)
      fmt::print("{} -> {}\n", paths[i].string(), written[i].string());
    return 0;
  }};
}

}  // namespace omniloc::apps
