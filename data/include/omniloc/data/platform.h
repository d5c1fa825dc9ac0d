#pragma once
// Platform model: wheel layout, encoders and the marker the ceiling camera tracks
// (`platform.yaml`, OpenCV FileStorage YAML).
//
// Body frame: origin at the platform centre, x forward, y left, z up; body twist
// (vx, vy, omega) in m/s and rad/s (or increments in m and rad).
// General omni/mecanum wheel i at p_i = (x_i, y_i) with drive direction angle delta_i and
// roller angle gamma_i, radius r_i:
//   r_i * dtheta_i = (v_p . a_i) / cos(gamma_i),  v_p = (vx - omega*y_i, vy + omega*x_i),
//   a_i = (cos(delta_i + gamma_i), sin(delta_i + gamma_i)).
// Wheel angles count positive when the wheel drives along its drive direction.
// Without explicit `wheels`, the paper's layout (Nakazato et al., Eq. (1)): wheel i at
// (L,0), (0,-L), (-L,0), (0,L), each driving counter-clockwise along the tangent, rows
// [0,1,L], [1,0,L], [0,-1,L], [-1,0,L] / r.
//
// Marker (`marker: leds`, the default when the key is absent, or `marker: apriltag`, which
// needs the `apriltag` entry; an entry present is checked whatever `marker` says): LEDs and
// tag both lie on the marker plane z = led_height [m] above the floor (the trackers' world).
// LEDs: `led_positions` (3x2, body frame x, y [m]). AprilTag: a map
//   apriltag: { family: tag36h11, id: 0, size: 0.24, x: 0, y: 0, yaw: 0 }
// `size` [m] is the edge of the black border's OUTER square (libapriltag's pose convention;
// the white quiet zone of one cell lies outside it); (x, y) [m] the tag centre and `yaw`
// [rad] the tag's rotation in the body frame. Tag frame, seen from above (the camera's side):
// x along the columns of the family's tag image (apriltag_to_image, left to right), y up its
// rows (bottom to top), origin at the centre; p_body = (x, y) + R(yaw) p_tag.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace omniloc::data {

struct WheelGeometry {
  Eigen::Vector2d p_body_m = Eigen::Vector2d::Zero();  // contact point in the body frame
  double drive_angle_rad = 0.0;   // direction the wheel rolls when it turns positive
  double roller_angle_rad = 0.0;  // 0 for omni wheels, +-pi/4 for mecanum wheels
  double radius_m = 0.0;
  double radius_reverse_m = 0.0;  // effective radius while the wheel turns negative; 0 = radius_m
};

// Effective wheel travel beyond the rigid model (calibrated, calib.yaml; docs/fusion.md).
// With m = (vx, vy, w) the causal moving average (time constant tau_s) of the twist of the
// wheel centre (body origin + wheel_centre_body_m),
// h_w = tanh(|w| / omega0), h_v = tanh(|(vx, vy)| / speed0), c2 = (vx^2 - vy^2) / (vx^2 + vy^2),
// each least-squares body increment becomes
//   (dx, dy) *= 1 + translation_while_rotating * h_w,
//   dphi     *= 1 + (rotation_while_translating + rotation_anisotropy * c2) * h_v:
// translation that happens while the platform turns (and rotation while it translates) is
// scaled apart from pure translation and pure rotation; the anisotropy separates motion along
// body x from motion along body y. All zero: the rigid model.
struct MotionTerms {
  double translation_while_rotating = 0.0;
  double rotation_while_translating = 0.0;
  double rotation_anisotropy = 0.0;
  double omega0_rad_s = 0.03;  // rotation rate at which h_w reaches tanh(1)
  double speed0_m_s = 0.01;    // speed at which h_v reaches tanh(1)
  double tau_s = 0.5;          // time constant of the moving average m
  Eigen::Vector2d wheel_centre_body_m = Eigen::Vector2d::Zero();  // -reference offset (calibration)
  bool active() const {
    return translation_while_rotating != 0.0 || rotation_while_translating != 0.0 || rotation_anisotropy != 0.0;
  }
};

enum class MarkerKind { kLeds, kAprilTag };

struct AprilTagMarker {
  std::string family = "tag36h11";  // libapriltag family (only tag36h11 so far)
  int id = 0;                       // the tag that counts; others are ignored
  double size_m = 0.0;              // black border's outer edge [m]
  Eigen::Vector2d centre_body_m = Eigen::Vector2d::Zero();  // tag centre in the body frame
  double yaw_rad = 0.0;             // rotation of the tag frame in the body frame
  // Corners of the black border's outer square in the body frame [m], rows in the order of
  // the tag frame's (-s/2, -s/2), (s/2, -s/2), (s/2, s/2), (-s/2, s/2) (counter-clockwise
  // seen from above).
  Eigen::Matrix<double, 4, 2> cornersBody() const;
};

struct Platform {
  double wheel_radius_m = 0.0;       // nominal radius, used for wheels without their own
  double half_base_m = 0.0;          // L: centre to wheel (paper layout), lever-arm scale otherwise
  double gear_ratio = 1.0;           // motor revolutions per wheel revolution
  double encoder_counts_per_rev = 0; // counts per motor revolution
  int encoder_bits = 0;              // counter width; counts wrap modulo 2^bits; 0 = no wrap
  std::optional<Eigen::Matrix<double, 3, 2>> led_positions_body_m;  // rows: LED 1..3 (x, y)
  double led_height_m = 0.0;         // marker plane (LEDs or tag) height above the floor
  MarkerKind marker = MarkerKind::kLeds;  // what the camera tracks
  std::optional<AprilTagMarker> apriltag;  // needed by marker == kAprilTag
  std::vector<WheelGeometry> wheels; // explicit layout; empty = the paper's four wheels
  MotionTerms motion;                // from a calibration; not part of platform.yaml

  // The wheel layout in effect: `wheels`, or the paper's layout from L and r.
  std::vector<WheelGeometry> layout() const;
  int wheelCount() const { return wheels.empty() ? 4 : static_cast<int>(wheels.size()); }
  // Wheel angle [rad] per encoder count.
  double radPerCount() const;
  // True when wheel travel is not the rigid model's: a reverse radius or motion terms
  // (odometry/travel_model.h applies them).
  bool hasTravelModel() const;
};

// The paper's four-wheel layout with equal radii.
std::vector<WheelGeometry> paperLayout(double radius_m, double half_base_m);

// J_wheels_twist (N x 3): wheel angle increments [rad] per body increment (dx, dy, dphi).
Eigen::MatrixX3d wheelJacobian(const std::vector<WheelGeometry>& wheels);

// Eq. (1): J = W R(phi)^T, wheel angles per world-frame increment (dx, dy, dphi).
Eigen::Matrix<double, 4, 3> paperJacobianWorld(double radius_m, double half_base_m, double phi_rad);

// Reads and validates platform.yaml; throws InputError naming the file and field.
Platform readPlatform(const std::filesystem::path& path);
void writePlatform(const Platform& platform, const std::filesystem::path& path);

}  // namespace omniloc::data
