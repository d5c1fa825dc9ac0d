#pragma once
// The calibration options shared by `calibrate` and `crossval` (CLI11 flags on either).

#include <omniloc/fusion/calibration.h>

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace omniloc::apps {

struct CalibrationFlags {
  fusion::CalibrationOptions options;
  std::string objective = "segments";
  std::vector<std::string> terms = {"none"};
  bool fix_half_base = false, fix_roller = false;
  // The options with the flags applied.
  fusion::CalibrationOptions resolved() const;
};

// Registers --objective, --segment, --stride, --robust-scale, --terms, --fix-half-base,
// --fix-roller-angle and --verbose-solver on `cmd`.
void addCalibrationFlags(CLI::App* cmd, const std::shared_ptr<CalibrationFlags>& flags);

}  // namespace omniloc::apps
