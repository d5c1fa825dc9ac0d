#pragma once
// Each subcommand registers its options on the parent app and returns the function that runs
// it; main() runs the chosen one and turns exceptions into one message and a non-zero exit.

#include <functional>

#include <CLI/CLI.hpp>

namespace omniloc::apps {

struct Command {
  CLI::App* cli;            // the subcommand, owned by the parent app
  std::function<int()> run; // runs it with the parsed options; returns the exit code
};

Command addImportCommand(CLI::App& app);
Command addEvaluateCommand(CLI::App& app);
Command addReplayCommand(CLI::App& app);
Command addTrackCommand(CLI::App& app);
Command addSimCommand(CLI::App& app);

}  // namespace omniloc::apps
