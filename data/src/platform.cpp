#include <omniloc/data/platform.h>

#include <omniloc/data/error.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "platform_check.h"
#include "yaml_fields.h"

namespace omniloc::data {

std::vector<WheelGeometry> paperLayout(double radius_m, double half_base_m) {
  const double L = half_base_m;
  const double pi = std::numbers::pi;
  return {
      {Eigen::Vector2d(L, 0.0), pi / 2, 0.0, radius_m},
      {Eigen::Vector2d(0.0, -L), 0.0, 0.0, radius_m},
      {Eigen::Vector2d(-L, 0.0), -pi / 2, 0.0, radius_m},
      {Eigen::Vector2d(0.0, L), pi, 0.0, radius_m},
  };
}

std::vector<WheelGeometry> Platform::layout() const {
  return wheels.empty() ? paperLayout(wheel_radius_m, half_base_m) : wheels;
}

double Platform::radPerCount() const {
  return 2.0 * std::numbers::pi / (encoder_counts_per_rev * gear_ratio);
}

bool Platform::hasTravelModel() const {
  if (motion.active()) return true;
  for (const WheelGeometry& w : wheels)
    if (w.radius_reverse_m > 0 && w.radius_reverse_m != w.radius_m) return true;
  return false;
}

Eigen::MatrixX3d wheelJacobian(const std::vector<WheelGeometry>& wheels) {
  Eigen::MatrixX3d J_wheels_twist(static_cast<Eigen::Index>(wheels.size()), 3);
  for (size_t i = 0; i < wheels.size(); ++i) {
    const WheelGeometry& w = wheels[i];
    const double angle = w.drive_angle_rad + w.roller_angle_rad;
    const double ax = std::cos(angle), ay = std::sin(angle);
    const double scale = 1.0 / (w.radius_m * std::cos(w.roller_angle_rad));
    const double x = w.p_body_m.x(), y = w.p_body_m.y();
    J_wheels_twist.row(static_cast<Eigen::Index>(i)) << ax * scale, ay * scale,
        (-y * ax + x * ay) * scale;
  }
  return J_wheels_twist;
}

Eigen::Matrix<double, 4, 3> paperJacobianWorld(double radius_m, double half_base_m,
                                               double phi_rad) {
  Eigen::Matrix<double, 4, 3> W;
  const double L = half_base_m;
  W << 0, 1, L, 1, 0, L, 0, -1, L, -1, 0, L;
  W /= radius_m;
  Eigen::Matrix3d R_world_body;
  const double c = std::cos(phi_rad), s = std::sin(phi_rad);
  R_world_body << c, -s, 0, s, c, 0, 0, 0, 1;
  return W * R_world_body.transpose();
}

namespace detail {

std::string kinematicsProblem(const Platform& p, std::string& field, bool check_encoder) {
  const double q = p.radPerCount();
  if (check_encoder && (!std::isfinite(q) || !(q > 0))) {
    field = "encoder_counts_per_rev";
    return fmt::format("with gear_ratio {} gives {} rad per count", p.gear_ratio, q);
  }
  field = p.wheels.empty() ? "half_base" : "wheels";
  const Eigen::MatrixX3d J = wheelJacobian(p.layout());
  const Eigen::Matrix3d JtJ = J.transpose() * J;
  if (!J.allFinite() || !JtJ.allFinite())
    return "wheel Jacobian overflows (radius or position out of double range)";
  Eigen::FullPivLU<Eigen::MatrixX3d> lu(J);
  if (lu.rank() < 3) return "layout cannot measure all three body velocities";
  field.clear();
  return {};
}

}  // namespace detail

Eigen::Matrix<double, 4, 2> AprilTagMarker::cornersBody() const {
  const double h = 0.5 * size_m, c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  const double tag[4][2] = {{-h, -h}, {h, -h}, {h, h}, {-h, h}};
  Eigen::Matrix<double, 4, 2> out;
  for (int i = 0; i < 4; ++i)
    out.row(i) << centre_body_m.x() + c * tag[i][0] - s * tag[i][1], centre_body_m.y() + s * tag[i][0] + c * tag[i][1];
  return out;
}

Platform readPlatform(const std::filesystem::path& path) {
  detail::YamlFile yaml(path);
  Platform p;
  p.wheel_radius_m = yaml.positive("wheel_radius");
  p.half_base_m = yaml.positive("half_base");
  p.gear_ratio = yaml.positive("gear_ratio");
  p.encoder_counts_per_rev = yaml.positive("encoder_counts_per_rev");
  const double bits = yaml.number("encoder_bits");
  if (bits != std::floor(bits) || bits < 0 || bits > 62)
    yaml.fail("encoder_bits", fmt::format("must be an integer in [0, 62], got {}", bits));
  p.encoder_bits = static_cast<int>(bits);
  if (yaml.has("led_positions")) {
    Eigen::MatrixXd leds = yaml.matrix("led_positions", 3, 2);
    // The tracker identifies the LEDs by their triangle and needs it for the heading.
    const Eigen::Vector2d a = leds.row(1) - leds.row(0), b = leds.row(2) - leds.row(0);
    const double area = 0.5 * std::abs(a.x() * b.y() - a.y() * b.x());
    const double longest = std::max({a.norm(), b.norm(), (b - a).norm()});
    if (!(area > 1e-3 * longest * longest))
      yaml.fail("led_positions", fmt::format("the three LEDs are (nearly) collinear (triangle area {:.3g} m^2)", area));
    p.led_positions_body_m = leds;
    p.led_height_m = yaml.number("led_height");
  }
  if (yaml.has("marker")) {
    const std::string kind = yaml.text("marker");
    if (kind == "apriltag")
      p.marker = MarkerKind::kAprilTag;
    else if (kind != "leds")
      yaml.fail("marker", fmt::format("must be leds or apriltag, got \"{}\"", kind));
  }
  // The tag entry is read (and checked) whenever present; `marker` says which is tracked.
  if (p.marker == MarkerKind::kAprilTag || yaml.has("apriltag")) {
    cv::FileNode node = yaml.node("apriltag");
    if (!node.isMap()) yaml.fail("apriltag", "must be a map of family, id, size, x, y, yaw");
    AprilTagMarker tag;
    tag.family = yaml.textIn(node, "family", "apriltag.");
    if (tag.family != "tag36h11")
      yaml.fail("apriltag.family", fmt::format("only tag36h11 is supported, got \"{}\"", tag.family));
    const double id = yaml.numberIn(node, "id", "apriltag.");
    if (id != std::floor(id) || id < 0 || id > 586)  // tag36h11 has 587 codes
      yaml.fail("apriltag.id", fmt::format("must be an integer in [0, 586] for tag36h11, got {}", id));
    tag.id = static_cast<int>(id);
    tag.size_m = yaml.numberIn(node, "size", "apriltag.");
    if (!(tag.size_m > 0)) yaml.fail("apriltag.size", fmt::format("must be positive, got {}", tag.size_m));
    tag.centre_body_m = {yaml.numberIn(node, "x", "apriltag."), yaml.numberIn(node, "y", "apriltag.")};
    tag.yaw_rad = yaml.numberIn(node, "yaw", "apriltag.");
    p.apriltag = tag;
    p.led_height_m = yaml.number("led_height");
  }
  if (yaml.has("wheels")) {
    cv::FileNode seq = yaml.node("wheels");
    if (!seq.isSeq() || seq.size() < 3)
      yaml.fail("wheels", "must be a sequence of at least 3 wheels");
    for (int i = 0; i < static_cast<int>(seq.size()); ++i) {
      const std::string prefix = fmt::format("wheels[{}].", i);
      cv::FileNode w = seq[i];
      WheelGeometry g;
      g.p_body_m.x() = yaml.numberIn(w, "x", prefix);
      g.p_body_m.y() = yaml.numberIn(w, "y", prefix);
      g.drive_angle_rad = yaml.numberIn(w, "drive_angle", prefix);
      g.roller_angle_rad = yaml.numberIn(w, "roller_angle", prefix);
      if (std::abs(std::cos(g.roller_angle_rad)) < 1e-3)
        yaml.fail(prefix + "roller_angle", "rollers at 90 degrees transmit no motion");
      g.radius_m = w["radius"].empty() ? p.wheel_radius_m : yaml.numberIn(w, "radius", prefix);
      if (!(g.radius_m > 0)) yaml.fail(prefix + "radius", "must be positive");
      p.wheels.push_back(g);
    }
  }
  std::string field;
  const std::string problem = detail::kinematicsProblem(p, field);
  if (!problem.empty()) yaml.fail(field, problem);
  return p;
}

void writePlatform(const Platform& p, const std::filesystem::path& path) {
  cv::FileStorage fs(path.string(), cv::FileStorage::WRITE);
  if (!fs.isOpened()) throw InputError(path.string(), 0, "", "cannot write file");
  fs << "wheel_radius" << p.wheel_radius_m;
  fs << "half_base" << p.half_base_m;
  fs << "gear_ratio" << p.gear_ratio;
  fs << "encoder_counts_per_rev" << p.encoder_counts_per_rev;
  fs << "encoder_bits" << p.encoder_bits;
  if (p.led_positions_body_m) {
    cv::Mat leds;
    Eigen::MatrixXd m = *p.led_positions_body_m;
    cv::eigen2cv(m, leds);
    fs << "led_positions" << leds;
    fs << "led_height" << p.led_height_m;
  }
  if (p.marker == MarkerKind::kAprilTag && !p.apriltag)
    throw std::invalid_argument("writePlatform: marker apriltag without its apriltag entry");
  if (p.apriltag) {
    if (!p.led_positions_body_m) fs << "led_height" << p.led_height_m;
    const AprilTagMarker& t = *p.apriltag;
    if (p.marker == MarkerKind::kAprilTag) fs << "marker" << "apriltag";
    fs << "apriltag" << "{" << "family" << t.family << "id" << t.id << "size" << t.size_m << "x" << t.centre_body_m.x()
       << "y" << t.centre_body_m.y() << "yaw" << t.yaw_rad << "}";
  }
  if (!p.wheels.empty()) {
    fs << "wheels" << "[";
    for (const WheelGeometry& w : p.wheels) {
      fs << "{" << "x" << w.p_body_m.x() << "y" << w.p_body_m.y() << "drive_angle"
         << w.drive_angle_rad << "roller_angle" << w.roller_angle_rad << "radius" << w.radius_m
         << "}";
    }
    fs << "]";
  }
}

}  // namespace omniloc::data
