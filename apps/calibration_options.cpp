#include "calibration_options.h"

#include <omniloc/fusion/validation.h>

#include <algorithm>

namespace omniloc::apps {

CalibrationFlags::CalibrationFlags() {
  options.motion_shape = fusion::groundTruthOptions().motion_shape;
}

fusion::CalibrationOptions CalibrationFlags::resolved(bool groundtruth) const {
  fusion::CalibrationOptions o = options;
  const bool trajectory = objective == "trajectory" || (objective == "auto" && groundtruth);
  o.objective = trajectory ? fusion::Objective::kTrajectory : fusion::Objective::kSegments;
  o.segment_s = segment_s > 0 ? segment_s : trajectory ? fusion::groundTruthOptions().segment_s : 1.0;
  auto has = [&](const char* t) {
    return std::find(terms.begin(), terms.end(), t) != terms.end() ||
           (groundtruth && std::find(terms.begin(), terms.end(), "auto") != terms.end());
  };
  o.estimate_reference_offset = has("offset");
  o.estimate_reverse_radii = has("reverse");
  o.estimate_motion_terms = has("motion") || has("turning");
  o.estimate_motion_anisotropy = has("motion") || has("anisotropy");
  o.estimate_half_base = !fix_half_base;
  o.estimate_roller_angle = !fix_roller;
  if (trajectory && groundtruth) o.heading_weight = fusion::groundTruthOptions().heading_weight;
  if (heading_weight >= 0) o.heading_weight = heading_weight;
  if (no_heading) o.heading_weight = 0;
  return o;
}

void addCalibrationFlags(CLI::App* cmd, const std::shared_ptr<CalibrationFlags>& f) {
  fusion::CalibrationOptions& o = f->options;
  cmd->add_option("--objective", f->objective,
                  "segments: relative motion over --segment seconds (robust to slip, honest sigmas);\n"
                  "trajectory: dead-reckoning error from each recording's first pose, poses --segment apart;\n"
                  "auto: trajectory against ground truth, segments against camera tracks (docs/calibration-cv.md)")
      ->capture_default_str()->check(CLI::IsMember({"auto", "segments", "trajectory"}));
  cmd->add_option("--segment", f->segment_s,
                  "Length of one relative-motion residual [s]; 0 = 0.1 for trajectory, 1 for segments")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--stride", o.stride_s, "Start of one segment to the next [s]; 0 = --segment (no overlap)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--robust-scale", o.robust_scale, "Cauchy loss scale in noise sigmas (0 = plain least squares)")
      ->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--terms", f->terms,
                  "Wheel-travel terms beyond radii, half base and roller angle (docs/fusion.md), comma\n"
                  "separated: offset (the reference point in the wheel frame), reverse (a radius per wheel\n"
                  "for negative rotation), turning (translation while turning, rotation while translating),\n"
                  "anisotropy (the latter's x/y anisotropy), motion (turning and anisotropy); none;\n"
                  "auto: all against ground truth, none against\n"
                  "camera tracks. Each is held at zero, with a warning, where the recordings do not\n"
                  "excite it.")
      ->delimiter(',')->capture_default_str()->check(CLI::IsMember({"auto", "offset", "reverse", "motion", "turning", "anisotropy", "none"}));
  cmd->add_option("--motion-omega0", o.motion_shape.omega0_rad_s,
                  "Motion terms: rotation rate [rad/s] at which 'turning' reaches tanh(1)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--motion-speed0", o.motion_shape.speed0_m_s,
                  "Motion terms: speed [m/s] at which 'translating' reaches tanh(1)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_option("--motion-tau", o.motion_shape.tau_s, "Motion terms: time constant of the twist average [s]")
      ->capture_default_str()->check(CLI::PositiveNumber);
  cmd->add_flag("--fix-half-base", f->fix_half_base, "Keep the half base at its nominal value");
  cmd->add_flag("--fix-roller-angle", f->fix_roller,
                "Mecanum layouts: keep the roller angles nominal (else their tangent is scaled by a fitted factor)");
  cmd->add_option("--heading-weight", f->heading_weight,
                  "Weight of the heading residuals against their noise (1: as measured; 0: positions only);\n"
                  "default 0.7 with the trajectory objective against ground truth, else 1")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--positions-only", f->no_heading,
                "Residuals of positions only, no heading (the objective OptiOdom minimises)");
  cmd->add_flag("--verbose-solver", o.verbose, "Print Ceres iterations");
}

}  // namespace omniloc::apps
