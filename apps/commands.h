#pragma once
// Each subcommand registers its options on the parent app and returns the function that runs
// it; main() runs the chosen one and turns exceptions into one message and a non-zero exit.

#include <omniloc/data/dataset.h>
#include <omniloc/odometry/slip.h>
#include <omniloc/vision/tracker.h>

#include <atomic>
#include <functional>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

namespace omniloc::apps {

struct Command {
  CLI::App* cli;            // the subcommand, owned by the parent app
  std::function<int()> run; // runs it with the parsed options; returns the exit code
};

Command addImportCommand(CLI::App& app);
Command addEvaluateCommand(CLI::App& app);
Command addReplayCommand(CLI::App& app);
Command addCalibrateCommand(CLI::App& app);
Command addTrackCommand(CLI::App& app);
Command addSimCommand(CLI::App& app);
Command addControlCommand(CLI::App& app);
Command addCameraCalibCommand(CLI::App& app);
Command addLiveCommand(CLI::App& app);
Command addCrossvalCommand(CLI::App& app);
Command addSlipcheckCommand(CLI::App& app);
Command addBatchCommand(CLI::App& app);

// --slip-noise, --radius-tolerance, --slip-window, --false-alarms-per-hour: the slip test (live).
void addSlipTestFlags(CLI::App* cmd, odometry::SlipOptions& slip);
// The test's flags and --slip-attribution (replay, slipcheck).
void addSlipFlags(CLI::App* cmd, odometry::SlipOptions& slip);
// --mjpg-colour (vision::VideoReaderOptions::mjpg_luma = !colour; replay, track).
void addMjpgColourFlag(CLI::App* cmd, bool& colour);
// The LED tracker's motion bounds, gate and windows as --track-* options (replay, track).
void addTrackerFlags(CLI::App* cmd, vision::TrackerOptions& tracker);

// Installs a SIGINT/SIGTERM handler that sets the returned flag (cleared here), so that a long
// command can finish the current item and close its files; with second_kills a second signal
// takes the default action.
std::atomic<bool>& stopOnSignals(bool second_kills);

}  // namespace omniloc::apps
