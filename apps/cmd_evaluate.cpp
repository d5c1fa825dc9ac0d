#include <omniloc/data/metrics.h>

#include <fmt/format.h>

#include "commands.h"

namespace omniloc::apps {

Command addEvaluateCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "evaluate",
      "Score an estimated trajectory against a reference (both TUM files on the same clock).\n"
      "Poses are matched by timestamp within --max-diff (--association); ATE is the position\n"
      "error after --align; RPE compares relative motions over --delta seconds (TUM RGB-D\n"
      "benchmark conventions). Prints a table; --json also writes the figures.\n"
      "Example: omniloc evaluate run-01/groundtruth.tum out/odometry.tum --align none");
  auto reference = std::make_shared<std::string>();
  auto estimate = std::make_shared<std::string>();
  auto align = std::make_shared<std::string>("se2");
  auto association = std::make_shared<std::string>("tum");
  auto rpe_convention = std::make_shared<std::string>("tum");
  auto opts = std::make_shared<data::EvaluateOptions>();
  auto json = std::make_shared<std::string>();
  cmd->add_option("REFERENCE.tum", *reference, "Reference trajectory (e.g. groundtruth.tum)")
      ->required()->check(CLI::ExistingFile);
  cmd->add_option("ESTIMATE.tum", *estimate, "Estimated trajectory")->required()->check(CLI::ExistingFile);
  cmd->add_option("--align", *align,
                  "none: raw poses (dead-reckoning error); first: first matched poses made equal;\n"
                  "se2: least-squares rotation + translation of positions (Horn)")
      ->capture_default_str()->check(CLI::IsMember({"none", "first", "se2"}));
  cmd->add_option("--association", *association,
                  "tum: as the TUM benchmark's associate.py: pairs within --max-diff taken greedily\n"
                  "by increasing time difference (an estimate that loses its nearest reference\n"
                  "takes the next; ties to the earlier reference);\n"
                  "unique: each estimate to its nearest reference only, one-to-one, the farther\n"
                  "of two estimates on one reference left unmatched (omniloc's earlier rule);\n"
                  "interpolate: the reference interpolated at each estimate time (both neighbours within\n"
                  "--max-diff): per-frame accuracy against a reference of a few hundred hertz")
      ->capture_default_str()->check(CLI::IsMember({"tum", "unique", "interpolate"}));
  cmd->add_option("--max-diff", opts->max_diff_s,
                  "Largest timestamp difference of a match [s] (tum: strictly less, as associate.py)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--delta", opts->delta_s, "RPE interval [s]")->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--rpe-convention", *rpe_convention,
                  "Relative error E from A = est_i^-1 est_j, B = ref_i^-1 ref_j (t_j = t_i + delta):\n"
                  "tum: E = A B^-1, as the TUM benchmark's evaluate_rpe.py;\n"
                  "evo: E = B^-1 A, as evo and the TUM RGB-D paper. Same rotation error; the\n"
                  "translation error differs when the heading error is not zero")
      ->capture_default_str()->check(CLI::IsMember({"tum", "evo"}));
  cmd->add_option("--json", *json, "Also write the figures to this JSON file");
  return {cmd, [=]() {
    data::EvaluateOptions o = *opts;
    o.alignment = data::parseAlignment(*align);
    o.association = data::parseAssociation(*association);
    o.rpe_convention = data::parseRpeConvention(*rpe_convention);
    const data::EvaluationResult r = data::evaluateFiles(*reference, *estimate, o);
    fmt::print("{}", data::formatTable(r));
    if (!json->empty()) data::writeJson(r, *json);
    return 0;
  }};
}

}  // namespace omniloc::apps
