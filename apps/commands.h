#pragma once
// Each subcommand registers its options on the parent app and returns the function that runs
// it; main() runs the chosen one and turns exceptions into one message and a non-zero exit.

#include <omniloc/data/dataset.h>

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

// replay: tracks the dataset's video into OUT/camera.tum, on the encoder clock when calib_file
// (may be empty) has camera_time_offset, else on the camera clock (with a warning). Returns the
// poses when they are on the encoder clock.
std::optional<data::Trajectory> writeCameraTrack(const data::Dataset& dataset, const std::string& calib_file,
                                                 const std::string& out_dir);

}  // namespace omniloc::apps
