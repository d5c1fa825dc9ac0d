#include <omniloc/data/error.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/data/platform.h>

#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "support/temp_dir.h"

namespace omniloc::data {
namespace {

TEST(Platform, PaperLayoutRowsMatchEq1) {
  const double r = 0.1, L = 0.25;
  Eigen::Matrix<double, 4, 3> W;
  W << 0, 1, L, 1, 0, L, 0, -1, L, -1, 0, L;
  W /= r;
  EXPECT_LT((wheelJacobian(paperLayout(r, L)) - W).norm(), 1e-12);
}

// Eq. (1): the world-frame Jacobian W R(phi)^T equals the general body model applied to the
// world increment rotated into the body frame, for any heading.
TEST(Platform, PaperWorldJacobianEqualsGeneralModelInBodyFrame) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  const double r = 0.1, L = 0.25;
  const Eigen::MatrixX3d J_body = wheelJacobian(paperLayout(r, L));
  for (int trial = 0; trial < 20; ++trial) {
    const double phi = u(rng);
    const Eigen::Vector3d dx_world(u(rng), u(rng), u(rng));
    Eigen::Matrix3d R_world_body;
    R_world_body << std::cos(phi), -std::sin(phi), 0, std::sin(phi), std::cos(phi), 0, 0, 0, 1;
    const Eigen::Vector3d dx_body = R_world_body.transpose() * dx_world;
    EXPECT_LT((paperJacobianWorld(r, L, phi) * dx_world - J_body * dx_body).norm(), 1e-12);
  }
}

// The general wheel model with 45-degree rollers reproduces the OptiOdom authors' rows
// (wheel travel per body motion) [1,-1,-k], [-1,-1,-k], [1,1,-k], [-1,1,-k].
TEST(Platform, OptiOdomLayoutMatchesAuthorsModel) {
  OptiOdomMetadata meta{"omni4", {0.2, 0.2}, {0.06, 0.06, 0.06, 0.06}};
  const Platform p = optiOdomPlatform(meta);
  const double k = 0.2, r = 0.03;
  Eigen::Matrix<double, 4, 3> travel;
  travel << 1, -1, -k, -1, -1, -k, 1, 1, -k, -1, 1, -k;
  EXPECT_LT((r * wheelJacobian(p.layout()) - travel).norm(), 1e-12);
}

TEST(Platform, ReadWriteRoundTrip) {
  test::TempDir dir;
  Platform p;
  p.wheel_radius_m = 0.1;
  p.half_base_m = 0.25;
  p.gear_ratio = 50;
  p.encoder_counts_per_rev = 2048;
  p.encoder_bits = 16;
  Eigen::Matrix<double, 3, 2> leds;
  leds << 0.1, 0.0, -0.05, 0.08, -0.05, -0.12;
  p.led_positions_body_m = leds;
  p.led_height_m = 0.6;
  writePlatform(p, dir.path() / "platform.yaml");
  const Platform q = readPlatform(dir.path() / "platform.yaml");
  EXPECT_EQ(q.wheel_radius_m, 0.1);
  EXPECT_EQ(q.encoder_bits, 16);
  ASSERT_TRUE(q.led_positions_body_m);
  EXPECT_LT((*q.led_positions_body_m - leds).norm(), 1e-15);
  EXPECT_TRUE(q.wheels.empty());
  EXPECT_EQ(q.marker, MarkerKind::kLeds);  // no marker key: the LEDs
  EXPECT_FALSE(q.apriltag);
  EXPECT_DOUBLE_EQ(q.radPerCount(), 2 * std::numbers::pi / (2048.0 * 50));

  const Platform o = optiOdomPlatform({"omni4", {0.2, 0.2}, {0.06, 0.061, 0.062, 0.063}});
  writePlatform(o, dir.path() / "o.yaml");
  const Platform o2 = readPlatform(dir.path() / "o.yaml");
  ASSERT_EQ(o2.wheels.size(), 4u);
  EXPECT_LT((wheelJacobian(o.layout()) - wheelJacobian(o2.layout())).norm(), 1e-9);
}

// marker: apriltag with its entry, written and read back; the tag's corners in the body frame.
TEST(Platform, AprilTagMarkerRoundTrip) {
  test::TempDir dir;
  Platform p;
  p.wheel_radius_m = 0.1;
  p.half_base_m = 0.25;
  p.encoder_counts_per_rev = 2048;
  p.led_height_m = 0.6;
  p.marker = MarkerKind::kAprilTag;
  AprilTagMarker tag;
  tag.id = 17;
  tag.size_m = 0.24;
  tag.centre_body_m = {0.03, -0.02};
  tag.yaw_rad = 0.3;
  p.apriltag = tag;
  writePlatform(p, dir.path() / "platform.yaml");
  const Platform q = readPlatform(dir.path() / "platform.yaml");
  EXPECT_EQ(q.marker, MarkerKind::kAprilTag);
  EXPECT_FALSE(q.led_positions_body_m);
  EXPECT_EQ(q.led_height_m, 0.6);
  ASSERT_TRUE(q.apriltag);
  EXPECT_EQ(q.apriltag->family, "tag36h11");
  EXPECT_EQ(q.apriltag->id, 17);
  EXPECT_EQ(q.apriltag->size_m, 0.24);
  EXPECT_EQ(q.apriltag->centre_body_m, Eigen::Vector2d(0.03, -0.02));
  EXPECT_EQ(q.apriltag->yaw_rad, 0.3);
  // Corner 0 is the tag frame's (-s/2, -s/2), rotated by yaw about the tag centre.
  const Eigen::Matrix<double, 4, 2> c = q.apriltag->cornersBody();
  const double h = 0.12, cy = std::cos(0.3), sy = std::sin(0.3);
  EXPECT_NEAR(c(0, 0), 0.03 - h * cy + h * sy, 1e-15);
  EXPECT_NEAR(c(0, 1), -0.02 - h * sy - h * cy, 1e-15);
  EXPECT_NEAR((c.row(0) - c.row(2)).norm(), 0.24 * std::sqrt(2.0), 1e-15);
  EXPECT_NEAR((c.row(1) - c.row(0)).norm(), 0.24, 1e-15);

  // Both markers described, the LEDs chosen: the tag entry survives the round trip.
  p.marker = MarkerKind::kLeds;
  Eigen::Matrix<double, 3, 2> leds;
  leds << 0.22, 0.0, -0.08, 0.14, -0.12, -0.12;
  p.led_positions_body_m = leds;
  writePlatform(p, dir.path() / "both.yaml");
  const Platform b = readPlatform(dir.path() / "both.yaml");
  EXPECT_EQ(b.marker, MarkerKind::kLeds);
  ASSERT_TRUE(b.apriltag && b.led_positions_body_m);
  EXPECT_EQ(b.apriltag->id, 17);
}

const char* kGood =
    "%YAML:1.0\n---\nwheel_radius: 0.1\nhalf_base: 0.25\ngear_ratio: 1\n"
    "encoder_counts_per_rev: 1000\nencoder_bits: 0\n";

TEST(Platform, RejectsMalformedFiles) {
  test::TempDir dir;
  auto path = dir.path() / "platform.yaml";
  auto check = [&](const std::string& content, const std::string& message) {
    dir.write("platform.yaml", content);
    test::expectError<InputError>([&] { readPlatform(path); }, path.string() + ": " + message);
  };
  check("%YAML:1.0\n---\nhalf_base: 0.25\n", "wheel_radius: missing");
  check("%YAML:1.0\n---\nwheel_radius: -0.1\n", "wheel_radius: must be positive, got -0.1");
  check("%YAML:1.0\n---\nwheel_radius: abc\n", "wheel_radius: not a number");
  check(std::string(kGood).replace(std::string(kGood).find("encoder_bits: 0"), 15, "encoder_bits: 7.5"),
        "encoder_bits: must be an integer in [0, 62], got 7.5");
  check(std::string(kGood) + "led_positions: !!opencv-matrix\n  rows: 2\n  cols: 2\n  dt: d\n  data: [0,0,1,1]\n",
        "led_positions: must be 3x2, got 2x2");
  check(std::string(kGood) + "wheels:\n  - { x: 1, y: 0, drive_angle: 0 }\n  - { x: 0, y: 1, drive_angle: 0, roller_angle: 0 }\n"
        "  - { x: 0, y: 1, drive_angle: 0, roller_angle: 0 }\n",
        "wheels[0].roller_angle: missing");
  // Three wheels all driving along x cannot see vy.
  check(std::string(kGood) + "wheels:\n  - { x: 1, y: 0, drive_angle: 0, roller_angle: 0 }\n"
        "  - { x: 0, y: 1, drive_angle: 0, roller_angle: 0 }\n  - { x: -1, y: 0, drive_angle: 0, roller_angle: 0 }\n",
        "wheels: layout cannot measure all three body velocities");
  const std::string tag = "led_height: 0.6\napriltag:\n  family: tag36h11\n  id: 3\n  size: 0.2\n  x: 0\n  y: 0\n  yaw: 0\n";
  auto with = [&](const std::string& from, const std::string& to) {
    std::string t = tag;
    t.replace(t.find(from), from.size(), to);
    return std::string(kGood) + "marker: apriltag\n" + t;
  };
  check(std::string(kGood) + "marker: apriltags\n", "marker: must be leds or apriltag, got \"apriltags\"");
  check(std::string(kGood) + "marker: 3\n", "marker: not a string");
  check(std::string(kGood) + "marker: apriltag\nled_height: 0.6\n", "apriltag: missing");
  check(with("family: tag36h11", "family: tag25h9"), "apriltag.family: only tag36h11 is supported, got \"tag25h9\"");
  check(with("id: 3", "id: 3.5"), "apriltag.id: must be an integer in [0, 586] for tag36h11, got 3.5");
  check(with("id: 3", "id: 587"), "apriltag.id: must be an integer in [0, 586] for tag36h11, got 587");
  check(with("size: 0.2", "size: -0.2"), "apriltag.size: must be positive, got -0.2");
  check(with("  yaw: 0\n", ""), "apriltag.yaw: missing");
  check(with("led_height: 0.6\n", ""), "led_height: missing");
  check(std::string(kGood) + "apriltag: 3\n", "apriltag: must be a map of family, id, size, x, y, yaw");
  // An entry that marker does not choose is still checked.
  check(std::string(kGood) + "marker: leds\n" + tag.substr(0, tag.find("  yaw")), "apriltag.yaw: missing");
  test::expectError<InputError>([&] { readPlatform(dir.path() / "nope.yaml"); },
                                (dir.path() / "nope.yaml").string() + ": no such file");
}

}  // namespace
}  // namespace omniloc::data
