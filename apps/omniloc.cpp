// omniloc: localisation, calibration and control of four-wheel omnidirectional platforms.

#include <omniloc/data/error.h>

#include <csignal>
#include <cstdio>
#include <vector>

#include <fmt/format.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "commands.h"

namespace omniloc::apps {
namespace {
std::atomic<bool> g_stop{false};
std::atomic<bool> g_second_kills{false};
extern "C" void onStopSignal(int sig) {
  g_stop = true;
  if (g_second_kills) std::signal(sig, SIG_DFL);
}
}  // namespace

std::atomic<bool>& stopOnSignals(bool second_kills) {
  g_stop = false;
  g_second_kills = second_kills;
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);
  return g_stop;
}
}  // namespace omniloc::apps

int main(int argc, char** argv) {
  spdlog::set_default_logger(spdlog::stderr_color_mt("omniloc"));
  spdlog::set_pattern("%^[%l]%$ %v");

  CLI::App app{
      "omniloc: wheel odometry, slip detection, calibration and evaluation for omnidirectional\n"
      "platforms with omni wheels (Nakazato et al.). Every command reads and writes the dataset\n"
      "folder described in docs/dataset.md. Run 'omniloc COMMAND --help' for details.",
      "omniloc"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "omniloc 0.1.0");
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Print debug messages");

  const std::vector<omniloc::apps::Command> commands = {
      omniloc::apps::addImportCommand(app),
      omniloc::apps::addReplayCommand(app),
      omniloc::apps::addEvaluateCommand(app),
      omniloc::apps::addCalibrateCommand(app),
      omniloc::apps::addTrackCommand(app),
      omniloc::apps::addSimCommand(app),
      omniloc::apps::addControlCommand(app),
      omniloc::apps::addCameraCalibCommand(app),
      omniloc::apps::addLiveCommand(app),
      omniloc::apps::addCrossvalCommand(app),
      omniloc::apps::addSlipcheckCommand(app),
      omniloc::apps::addBatchCommand(app),
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (verbose) spdlog::set_level(spdlog::level::debug);
  try {
    for (const omniloc::apps::Command& c : commands)
      if (c.cli->parsed()) return c.run();
  } catch (const omniloc::data::InputError& e) {
    fmt::print(stderr, "omniloc: error: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "omniloc: error: {}\n", e.what());
    return 1;
  }
  return 1;
}
