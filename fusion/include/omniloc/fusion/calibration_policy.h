#pragma once
// How `omniloc calibrate` and `omniloc replay` treat detected slip when calibrating, and what
// they fall back to: the policy in one place (the reasons: docs/calibration-cv.md).
// - Exclusion: segments overlapping a detected slip interval, widened by a margin each side
//   (slip.h places each end within one window), are left out; the robust loss bounds the rest.
// - SlipHandling::kAuto excludes except under the trajectory objective (on the real OptiOdom
//   sessions the detector's false alarms fragment its chains and raise the held-out error) and
//   on platforms without slip detection (not 4 wheels); it drops the exclusion again and
//   calibrates with the slip kept in when excluding leaves out more than half of the segments
//   (segments_excluded > segments) or leaves too few to calibrate at all.
// - Offset only: radii, half base and roller angle held, the camera clock offset estimated alone
//   (replay, when a calibration lacks the offset or the recording is too short for the rest).

#include <omniloc/fusion/calibration.h>
#include <omniloc/odometry/slip.h>

#include <cstddef>
#include <functional>
#include <vector>

namespace omniloc::fusion {

enum class SlipHandling { kExclude, kKeep, kAuto };

// Whether detected slip intervals are excluded: kExclude always (slip detection needs 4 wheels,
// which the caller reports), kKeep never, kAuto for the segment objective on 4 wheels.
bool excludesSlip(SlipHandling handling, Objective objective, int wheel_count);

// The detected intervals widened by margin_s [s] each side (encoder clock).
std::vector<TimeInterval> slipExclusions(const std::vector<odometry::SlipInterval>& slips, double margin_s);

// `options` with the camera clock offset the only parameter estimated.
CalibrationOptions offsetOnly(CalibrationOptions options);

struct SlipPolicyResult {
  CalibrationResult result;
  bool exclusion_dropped = false;  // kAuto: calibrated again with the slip kept in
  size_t intervals_dropped = 0;    // the excluded intervals that this dropped
};

// calibrate() with the recordings' exclusions; under kAuto the fallback above, `on_drop` told
// the number of intervals dropped before the second calibration. Throws std::invalid_argument
// as calibrate() does (kAuto: from the second calibration).
SlipPolicyResult calibrateWithSlipPolicy(const data::Platform& platform,
                                         const std::vector<CalibrationRecording>& recordings,
                                         const CalibrationOptions& options, SlipHandling handling,
                                         const std::function<void(size_t intervals)>& on_drop = {});

}  // namespace omniloc::fusion
