#pragma once
// The calibration options shared by `calibrate` and `crossval` (CLI11 flags on either).

#include <omniloc/fusion/calibration.h>

#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

namespace omniloc::apps {

// Defaults chosen by cross-validation over the OptiOdom sessions of both robots
// (docs/calibration-cv.md): against motion capture, the trajectory objective with poses 0.1 s
// apart and all wheel-travel terms; against camera tracks (gaps, slip exclusion, clock offset)
// the segment objective over 1 s without terms (validated on the simulator only).
struct CalibrationFlags {
  fusion::CalibrationOptions options;
  std::string objective = "auto";
  double segment_s = 0;  // 0: by objective
  std::vector<std::string> terms = {"auto"};
  bool fix_half_base = false, fix_roller = false, no_heading = false;
  double heading_weight = -1;  // < 0: the default of fusion::groundTruthOptions() / CalibrationOptions
  CalibrationFlags();  // motion-term shape of fusion::groundTruthOptions()
  // The options with the flags applied, for a ground-truth or a camera reference.
  fusion::CalibrationOptions resolved(bool groundtruth) const;
};

// Registers --objective, --segment, --stride, --robust-scale, --terms, --fix-half-base,
// --fix-roller-angle and --verbose-solver on `cmd`.
void addCalibrationFlags(CLI::App* cmd, const std::shared_ptr<CalibrationFlags>& flags);

}  // namespace omniloc::apps
