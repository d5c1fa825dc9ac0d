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
}

Platform applyCalibration(const Platform& platform, const Calibration& calib,
                          const std::string& calib_file) {
  std::vector<WheelGeometry> wheels = platform.layout();
  if (calib.wheel_radii_m.size() != wheels.size())
    throw InputError(calib_file, 0, "wheel_radii",
                     fmt::format("has {} radii but the platform has {} wheels",
                                 calib.wheel_radii_m.size(), wheels.size()));
  const double scale = calib.half_base_m / platform.half_base_m;
  for (size_t i = 0; i < wheels.size(); ++i) {
    wheels[i].radius_m = calib.wheel_radii_m[i];
    wheels[i].p_body_m *= scale;
    if (calib.roller_angle_scale)
      wheels[i].roller_angle_rad = std::atan(*calib.roller_angle_scale * std::tan(wheels[i].roller_angle_rad));
  }
  Platform out = platform;
  out.wheels = wheels;
  out.half_base_m = calib.half_base_m;
  std::string field;
  const std::string problem = detail::kinematicsProblem(out, field, false);
  if (!problem.empty())
    throw InputError(calib_file, 0, "half_base", fmt::format("applied to the platform: {}", problem));
  return out;
}

}  // namespace omniloc::data
