#pragma once
// Platform pose from LED pixels: rays through the calibrated camera onto the LED plane.
//
// Frames: world = floor (z = 0, z up), p_camera = T_camera_world * p_world; the LEDs lie on the
// plane z = led_height. A pixel is undistorted (Newton on OpenCV's k1 k2 p1 p2 k3 model), cast
// as a ray from the camera centre and cut with that plane, giving q_world (x, y) [m] and its
// Jacobian J_q_px, so that Cov(q) = J_q_px Cov(px) J_q_px^T.
// Pose model: q_i = t + R(phi) p_i for point i (an LED, a tag corner) at p_i in the body
// frame; fitPose minimises
// sum_i r_i^T Cov(q_i)^-1 r_i, r_i = t + R(phi) p_i - q_i (weighted Procrustes start, then
// Gauss-Newton); covariance of (x, y, phi) = H^-1 at the optimum.
// Rolling shutter: LED i seen dt_i after the frame time by a platform moving at the world rates
// v = (vx, vy, omega) is q_i = t + v_xy dt_i + R(phi + omega dt_i) p_i; (t, phi) is the pose
// at the frame time (v known, dt_i = 0 and v = 0 for a global shutter).

#include <omniloc/data/camera.h>

#include <Eigen/Core>
#include <optional>
#include <vector>

#include <mrpt/math/TPose2D.h>

namespace omniloc::vision {

class PlaneCamera {
 public:
  PlaneCamera(const data::CameraModel& camera, double plane_height_m);

  // Plane point of a pixel (and J_q_px); nullopt if the ray misses the plane in front of the
  // camera or the undistortion does not converge.
  std::optional<Eigen::Vector2d> pixelToPlane(const Eigen::Vector2d& px,
                                              Eigen::Matrix2d* J_q_px = nullptr) const;
  // Pixel of a plane point (pinhole + distortion); nullopt behind the camera.
  std::optional<Eigen::Vector2d> planeToPixel(const Eigen::Vector2d& q_world) const;
  // Normalised undistorted coordinates of a pixel (and J_xn_px).
  std::optional<Eigen::Vector2d> undistort(const Eigen::Vector2d& px, Eigen::Matrix2d* J_xn_px = nullptr) const;
  // Metres on the plane per pixel near the image centre (for search-window sizes).
  double metresPerPixel() const { return metres_per_px_; }
  const data::CameraModel& model() const { return camera_; }
  double planeHeight() const { return plane_height_m_; }

 private:
  data::CameraModel camera_;
  double plane_height_m_;
  Eigen::Matrix3d R_world_camera_;
  Eigen::Vector3d p_world_camera_;
  double metres_per_px_;
};

// One plane point of a body point: an LED (LedTracker) or a tag corner (AprilTagTracker).
struct LedObservation {
  int led = 0;                                            // row of the body points (LED 0..2, corner 0..3)
  Eigen::Vector2d q_world = Eigen::Vector2d::Zero();      // on the LED plane [m]
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Identity();
  double dt_s = 0.0;                                      // exposure time - frame time (rolling shutter)
};

struct PoseFit {
  mrpt::math::TPose2D T_world_body;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // (x [m], y [m], phi [rad])
  double chi2 = 0;  // sum of r^T Cov^-1 r at the optimum; 2 n - 3 degrees of freedom
};

// points_body_m: rows p_i (x, y) [m] (the three LEDs, the four tag corners). Needs >= 2
// observations of distinct rows; nullopt otherwise.
// extra_sigma_m: isotropic model error added to every Cov(q_i) for the weights (0 = pure
// pixel noise) - the gates use it to allow for LED-position and calibration errors.
std::optional<PoseFit> fitPose(Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, 2>> points_body_m,
                               const std::vector<LedObservation>& observations,
                               double extra_sigma_m = 0.0,
                               const Eigen::Vector3d& v_world = Eigen::Vector3d::Zero());

}  // namespace omniloc::vision
