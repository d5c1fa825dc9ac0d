#include "calibration_options.h"

#include <algorithm>

namespace omniloc::apps {

fusion::CalibrationOptions CalibrationFlags::resolved() const {
  fusion::CalibrationOptions o = options;
  o.objective = objective == "trajectory" ? fusion::Objective::kTrajectory : fusion::Objective::kSegments;
  auto has = [&](const char* t) { return std::find(terms.begin(), terms.end(), t) != terms.end(); };
  o.estimate_reference_offset = has("offset");
  o.estimate_reverse_radii = has("reverse");
  o.estimate_motion_terms = has("motion");
  o.estimate_half_base = !fix_half_base;
  o.estimate_roller_angle = !fix_roller;
  return o;
}

void addCalibrationFlags(CLI::App* cmd, const std::shared_ptr<CalibrationFlags>& f) {
  fusion::CalibrationOptions& o = f->options;
  cmd->add_option("--objective", f->objective,
                  "segments: relative motion over --segment seconds (robust to slip, honest sigmas);\n"
                  "trajectory: dead-reckoning error from each recording's first pose, poses --segment apart")
      ->capture_default_str()->check(CLI::IsMember({"segments", "trajectory"}));
  cmd->add_option("--segment", o.segment_s, "Length of one relative-motion residual [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--stride", o.stride_s, "Start of one segment to the next [s]; 0 = --segment (no overlap)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--robust-scale", o.robust_scale, "Cauchy loss scale in noise sigmas (0 = plain least squares)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--terms", f->terms,
                  "Wheel-travel terms beyond radii, half base and roller angle (docs/fusion.md), comma\n"
                  "separated: offset (the reference point in the wheel frame), reverse (a radius per wheel\n"
                  "for negative rotation), motion (translation while turning, rotation while translating\n"
                  "and its x/y anisotropy); none. Each is held at zero, with a warning, where the\n"
                  "recordings do not excite it.")
      ->delimiter(',')->capture_default_str()->check(CLI::IsMember({"offset", "reverse", "motion", "none"}));
  cmd->add_flag("--fix-half-base", f->fix_half_base, "Keep the half base at its nominal value");
  cmd->add_flag("--fix-roller-angle", f->fix_roller,
                "Mecanum layouts: keep the roller angles nominal (else their tangent is scaled by a fitted factor)");
  cmd->add_flag("--verbose-solver", o.verbose, "Print Ceres iterations");
}

}  // namespace omniloc::apps
