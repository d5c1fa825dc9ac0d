#pragma once
// `calib.yaml` (OpenCV FileStorage): calibrated wheel radii [m] (one per wheel), half base
// [m], camera time offset [s] (t_encoder = t_camera + offset), each with its 1-sigma; and, when
// the calibration estimated them, the wheel-travel terms: per-wheel reverse radii [m], the
// position of the pose reference (mocap body, LED pattern) in the wheel frame [m], and the
// motion terms of platform.h.
// Applied to a platform, the radii replace the per-wheel radii, every wheel position is
// scaled by half_base / platform.half_base (for the paper's layout that is L itself) and
// shifted by -reference_offset (so that the body frame is the reference's), for mecanum
// wheels the roller angles become atan(roller_angle_scale * tan(gamma_i)), and the reverse
// radii and motion terms are copied.

#include <omniloc/data/platform.h>

#include <filesystem>
#include <optional>
#include <vector>

namespace omniloc::data {

struct Calibration {
  std::vector<double> wheel_radii_m;
  std::vector<double> wheel_radii_sigma_m;    // empty when unknown
  double half_base_m = 0.0;
  std::optional<double> half_base_sigma_m;
  std::optional<double> roller_angle_scale;     // effective / nominal tan(roller angle)
  std::optional<double> roller_angle_scale_sigma;
  std::optional<double> camera_time_offset_s;
  std::optional<double> camera_time_offset_sigma_s;
  std::vector<double> wheel_radii_reverse_m;        // empty: as wheel_radii
  std::vector<double> wheel_radii_reverse_sigma_m;
  std::optional<Eigen::Vector2d> reference_offset_m;  // reference point in the wheel frame
  std::optional<Eigen::Vector2d> reference_offset_sigma_m;
  std::optional<MotionTerms> motion;
  std::optional<Eigen::Vector3d> motion_sigma;      // of its three coefficients
};

Calibration readCalibration(const std::filesystem::path& path);
void writeCalibration(const Calibration& calib, const std::filesystem::path& path);

// Platform with the calibration applied; throws InputError if the wheel count differs.
Platform applyCalibration(const Platform& platform, const Calibration& calib,
                          const std::string& calib_file = "calib.yaml");

}  // namespace omniloc::data
