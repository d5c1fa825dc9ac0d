#include <omniloc/data/calibration.h>

#include <omniloc/data/error.h>

#include <cmath>

#include <fmt/format.h>

#include "platform_check.h"
#include "yaml_fields.h"

namespace omniloc::data {

Calibration readCalibration(const std::filesystem::path& path) {
  detail::YamlFile yaml(path);
  Calibration c;
  c.wheel_radii_m = yaml.numbers("wheel_radii");
  if (c.wheel_radii_m.size() < 3) yaml.fail("wheel_radii", "needs one radius per wheel (at least 3)");
  for (size_t i = 0; i < c.wheel_radii_m.size(); ++i)
    if (!(c.wheel_radii_m[i] > 0)) yaml.fail(fmt::format("wheel_radii[{}]", i), "must be positive");
  c.half_base_m = yaml.positive("half_base");
  if (yaml.has("wheel_radii_sigma")) {
    c.wheel_radii_sigma_m = yaml.numbers("wheel_radii_sigma");
    if (c.wheel_radii_sigma_m.size() != c.wheel_radii_m.size())
      yaml.fail("wheel_radii_sigma", "must have one entry per wheel radius");
    for (size_t i = 0; i < c.wheel_radii_sigma_m.size(); ++i)
      if (c.wheel_radii_sigma_m[i] < 0) yaml.fail(fmt::format("wheel_radii_sigma[{}]", i), "must not be negative");
  }
  auto sigma = [&](const char* key) {
    const double v = yaml.number(key);
    if (v < 0) yaml.fail(key, fmt::format("must not be negative, got {}", v));
    return v;
  };
  if (yaml.has("half_base_sigma")) c.half_base_sigma_m = sigma("half_base_sigma");
  if (yaml.has("roller_angle_scale")) c.roller_angle_scale = yaml.positive("roller_angle_scale");
  if (yaml.has("roller_angle_scale_sigma")) c.roller_angle_scale_sigma = sigma("roller_angle_scale_sigma");
  if (yaml.has("camera_time_offset")) c.camera_time_offset_s = yaml.number("camera_time_offset");
  if (yaml.has("camera_time_offset_sigma")) c.camera_time_offset_sigma_s = sigma("camera_time_offset_sigma");
  auto perWheel = [&](const char* key, bool positive) {
    std::vector<double> v = yaml.numbers(key);
    if (v.size() != c.wheel_radii_m.size()) yaml.fail(key, "must have one entry per wheel radius");
    for (size_t i = 0; i < v.size(); ++i)
      if (positive ? !(v[i] > 0) : v[i] < 0)
        yaml.fail(fmt::format("{}[{}]", key, i), positive ? "must be positive" : "must not be negative");
    return v;
  };
  if (yaml.has("wheel_radii_reverse")) c.wheel_radii_reverse_m = perWheel("wheel_radii_reverse", true);
  if (yaml.has("wheel_radii_reverse_sigma")) c.wheel_radii_reverse_sigma_m = perWheel("wheel_radii_reverse_sigma", false);
  auto vec = [&](const char* key, size_t n, bool nonnegative) {
    const std::vector<double> v = yaml.numbers(key);
    if (v.size() != n) yaml.fail(key, fmt::format("needs {} numbers, got {}", n, v.size()));
    for (size_t i = 0; i < n; ++i)
      if (nonnegative && v[i] < 0) yaml.fail(fmt::format("{}[{}]", key, i), "must not be negative");
    return v;
  };
  if (yaml.has("reference_offset")) {
    const auto v = vec("reference_offset", 2, false);
    c.reference_offset_m = Eigen::Vector2d(v[0], v[1]);
  }
  if (yaml.has("reference_offset_sigma")) {
    const auto v = vec("reference_offset_sigma", 2, true);
    c.reference_offset_sigma_m = Eigen::Vector2d(v[0], v[1]);
  }
  if (yaml.has("motion_terms")) {
    const auto v = vec("motion_terms", 3, false);
    MotionTerms m;
    m.translation_while_rotating = v[0];
    m.rotation_while_translating = v[1];
    m.rotation_anisotropy = v[2];
    m.omega0_rad_s = yaml.positive("motion_omega0");
    m.speed0_m_s = yaml.positive("motion_speed0");
    m.tau_s = yaml.positive("motion_time_constant");
    c.motion = m;
  }
  if (yaml.has("motion_terms_sigma")) {
    const auto v = vec("motion_terms_sigma", 3, true);
    c.motion_sigma = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return c;
}

void writeCalibration(const Calibration& c, const std::filesystem::path& path) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError(path.string(), 0, "", "cannot write file");
  fs << "wheel_radii" << c.wheel_radii_m;
  if (!c.wheel_radii_sigma_m.empty()) fs << "wheel_radii_sigma" << c.wheel_radii_sigma_m;
  fs << "half_base" << c.half_base_m;
  if (c.half_base_sigma_m) fs << "half_base_sigma" << *c.half_base_sigma_m;
  if (c.roller_angle_scale) fs << "roller_angle_scale" << *c.roller_angle_scale;
  if (c.roller_angle_scale_sigma) fs << "roller_angle_scale_sigma" << *c.roller_angle_scale_sigma;
  if (c.camera_time_offset_s) fs << "camera_time_offset" << *c.camera_time_offset_s;
  if (c.camera_time_offset_sigma_s) fs << "camera_time_offset_sigma" << *c.camera_time_offset_sigma_s;
  if (!c.wheel_radii_reverse_m.empty()) fs << "wheel_radii_reverse" << c.wheel_radii_reverse_m;
  if (!c.wheel_radii_reverse_sigma_m.empty()) fs << "wheel_radii_reverse_sigma" << c.wheel_radii_reverse_sigma_m;
  auto vec = [](const auto& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  if (c.reference_offset_m) fs << "reference_offset" << vec(*c.reference_offset_m);
  if (c.reference_offset_sigma_m) fs << "reference_offset_sigma" << vec(*c.reference_offset_sigma_m);
  if (c.motion) {
    fs << "motion_terms"
       << std::vector<double>{c.motion->translation_while_rotating, c.motion->rotation_while_translating,
                              c.motion->rotation_anisotropy};
    fs << "motion_omega0" << c.motion->omega0_rad_s << "motion_speed0" << c.motion->speed0_m_s
       << "motion_time_constant" << c.motion->tau_s;
  }
  if (c.motion_sigma) fs << "motion_terms_sigma" << vec(*c.motion_sigma);
}

Platform applyCalibration(const Platform& platform, const Calibration& calib,
                          const std::string& calib_file) {
  std::vector<WheelGeometry> wheels = platform.layout();
  if (calib.wheel_radii_m.size() != wheels.size())
    throw InputError(calib_file, 0, "wheel_radii",
                     fmt::format("has {} radii but the platform has {} wheels",
                                 calib.wheel_radii_m.size(), wheels.size()));
  if (!calib.wheel_radii_reverse_m.empty() && calib.wheel_radii_reverse_m.size() != wheels.size())
    throw InputError(calib_file, 0, "wheel_radii_reverse",
                     fmt::format("has {} radii but the platform has {} wheels", calib.wheel_radii_reverse_m.size(),
                                 wheels.size()));
  const double scale = calib.half_base_m / platform.half_base_m;
  const Eigen::Vector2d offset = calib.reference_offset_m.value_or(Eigen::Vector2d::Zero());
  for (size_t i = 0; i < wheels.size(); ++i) {
    wheels[i].radius_m = calib.wheel_radii_m[i];
    wheels[i].radius_reverse_m = calib.wheel_radii_reverse_m.empty() ? 0.0 : calib.wheel_radii_reverse_m[i];
    wheels[i].p_body_m = wheels[i].p_body_m * scale - offset;
    if (calib.roller_angle_scale)
      wheels[i].roller_angle_rad = std::atan(*calib.roller_angle_scale * std::tan(wheels[i].roller_angle_rad));
  }
  Platform out = platform;
  out.wheels = wheels;
  out.half_base_m = calib.half_base_m;
  if (calib.motion) {
    out.motion = *calib.motion;
    out.motion.wheel_centre_body_m = -offset;
  }
  std::string field;
  const std::string problem = detail::kinematicsProblem(out, field, false);
  if (!problem.empty())
    throw InputError(calib_file, 0, "half_base", fmt::format("applied to the platform: {}", problem));
  return out;
}

}  // namespace omniloc::data
