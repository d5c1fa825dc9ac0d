#include <omniloc/fusion/calibration_policy.h>

#include <stdexcept>

namespace omniloc::fusion {

bool excludesSlip(SlipHandling handling, Objective objective, int wheel_count) {
  switch (handling) {
    case SlipHandling::kExclude: return true;
    case SlipHandling::kKeep: return false;
    case SlipHandling::kAuto: return objective != Objective::kTrajectory && wheel_count == 4;
  }
  return false;
}

std::vector<TimeInterval> slipExclusions(const std::vector<odometry::SlipInterval>& slips, double margin_s) {
  std::vector<TimeInterval> out;
  out.reserve(slips.size());
  for (const odometry::SlipInterval& s : slips) out.push_back({s.t_start_s - margin_s, s.t_end_s + margin_s});
  return out;
}

CalibrationOptions offsetOnly(CalibrationOptions options) {
  options.estimate_radii = options.estimate_half_base = options.estimate_roller_angle = false;
  return options;
}

SlipPolicyResult calibrateWithSlipPolicy(const data::Platform& platform,
                                         const std::vector<CalibrationRecording>& recordings,
                                         const CalibrationOptions& options, SlipHandling handling,
                                         const std::function<void(size_t)>& on_drop) {
  SlipPolicyResult out;
  try {
    out.result = calibrate(platform, recordings, options);
    out.exclusion_dropped = handling == SlipHandling::kAuto && out.result.segments_excluded > out.result.segments;
  } catch (const std::invalid_argument&) {
    if (handling != SlipHandling::kAuto) throw;
    out.exclusion_dropped = true;  // too few segments left: the run without exclusion reports any other cause again
  }
  if (!out.exclusion_dropped) return out;
  std::vector<CalibrationRecording> kept = recordings;
  for (CalibrationRecording& r : kept) {
    out.intervals_dropped += r.excluded.size();
    r.excluded.clear();
  }
  if (on_drop) on_drop(out.intervals_dropped);
  out.result = calibrate(platform, kept, options);
  return out;
}

}  // namespace omniloc::fusion
