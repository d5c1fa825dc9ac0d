#pragma once
// Synthetic ceiling-camera frames of the platform's three LEDs.
//
// Frames: world = floor (z = 0, z up); LED i sits at T_world_body * led_positions row i,
// z = led_height; p_camera = T_camera_world * p_world; pixels follow OpenCV (pinhole, 5-coefficient
// distortion k1 k2 p1 p2 k3, pixel (c, r) centred at u = c, v = r, covering [c-0.5, c+0.5]).
//
// Image model (DN on the 8-bit scale), in the order a camera forms it:
//   light  L = V(u, v) * (background + sum of spots)        (optics: vignetting V)
//   charge Q = bloom(L)                                       (sensor: full well, blooming)
//   I = round_sat(gain * Q + N(0, noise_sigma))               (amplifier, read noise, ADC)
// round_sat rounds and saturates (8-bit: [0, 255]; 16-bit: x256, [0, 65535]): a spot whose
// peak exceeds full scale clips there (saturation). Effects, each off by default:
// - vignetting: V = 1 - a (1 - cos^4 theta), theta the pixel's field angle (its undistorted ray
//   against the optical axis), a = CameraEffects::vignetting (1: the natural cos^4 law).
// - blooming: a pixel's charge above the full well (full_well_dn) spills into its two vertical
//   neighbours of the same column, half to each, repeated until no pixel exceeds the well (as
//   CCD / CMOS columns bloom); charge is conserved except what spills past the top or bottom
//   row. Off: charge above the well stays where it is and only the ADC clips it.
// A spot is an isotropic
// Gaussian of peak `peak` and sigma `spot_sigma_px` centred at the projected point, integrated
// exactly over each pixel's area (erf), so that its intensity centroid is the projection. Motion
// blur: the spot is averaged over `exposure_samples` sub-poses spread evenly (mid-sample times)
// along the piecewise-linear SE(2) path through T_world_body_exposure.
// Rolling shutter (camera.rolling_shutter_readout_s > 0, data/camera.h): each pixel row of an
// LED spot is exposed over its own interval, centred rowTimeOffset(row) after the frame time,
// so the spot is drawn row by row from FrameScene::T_world_body_at over that row's exposure.
// AprilTag (platform marker apriltag, instead of the LEDs): the family's tag image
// (apriltag_to_image: the 8 x 8 cells inside the black border's outer edge plus a one-cell
// white quiet zone) lies on the marker plane at AprilTagMarker's pose; white cells record
// tag_white, black cells tag_black (DN at gain 1, replacing the background). Each pixel
// averages tag_supersample^2 points over its area (stratified, jittered by a fixed hash of pixel
// and sample so that an edge along the pixel grid is not quantised alike in every pixel; rays
// through the distortion cut with the plane) at each exposure sub-pose, then a Gaussian of
// tag_blur_sigma_px (optics).

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>

#include <Eigen/Core>
#include <array>
#include <functional>
#include <random>
#include <vector>

#include <mrpt/math/TPose2D.h>
#include <opencv2/core/mat.hpp>

namespace omniloc::render {

struct CameraEffects {            // defaults: a realistic 640x480 ceiling camera
  double spot_sigma_px = 1.3;     // Gaussian LED spot (before motion blur)
  double led_peak = 180;          // peak DN at gain 1 (8-bit scale)
  double background = 15;         // DN
  double noise_sigma = 2.0;       // DN, Gaussian sensor noise (0 = none)
  double gain = 1.0;               // amplifier gain applied to the charge (before noise)
  double vignetting = 0.0;        // a of V = 1 - a (1 - cos^4 theta); 0 = off, 1 = cos^4
  bool blooming = false;          // charge above full_well_dn spills along the column
  double full_well_dn = 255.0;    // pixel well [DN at gain 1]; blooming only
  int exposure_samples = 8;       // sub-poses integrated over the exposure (motion blur)
  bool sixteen_bit = false;       // CV_16UC1 (DN scaled x256) instead of CV_8UC1
  bool colour = false;            // 3-channel BGR (gray replicated) instead of one channel
  std::vector<Eigen::Vector3d> reflections_world;  // static bright spots, world frame [m]
  double reflection_peak = 150;
  double distractor_peak = 180;   // DN of FrameScene::distractors_world spots
  double tag_white = 200;         // AprilTag white cells [DN]
  double tag_black = 25;          // AprilTag black cells [DN]
  int tag_supersample = 4;        // points per pixel side (pixel-area integration)
  double tag_blur_sigma_px = 0.8; // optical blur of the tag (0 = none)
};

struct FrameScene {
  std::vector<mrpt::math::TPose2D> T_world_body_exposure;  // >= 1 poses spanning the exposure
  std::array<bool, 3> led_visible{true, true, true};       // false = occluded
  std::vector<Eigen::Vector3d> distractors_world;          // moving bright spots this frame [m]
  // Rolling shutter only: the body pose dt_s after the frame time, and the exposure length.
  std::function<mrpt::math::TPose2D(double dt_s)> T_world_body_at;
  double exposure_s = 0.0;
};

// LED i's centre in the world: T_world_body * led_positions row i, at z = led_height.
// Throws std::invalid_argument if the platform has no led_positions or i is not 0..2.
Eigen::Vector3d ledWorld(const data::Platform&, const mrpt::math::TPose2D& T_world_body, int led);

// Pixel of a world point through T_camera_world, pinhole and OpenCV distortion.
// Throws std::invalid_argument for a point at or behind the camera plane.
Eigen::Vector2d projectWorldPoint(const data::CameraModel&, const Eigen::Vector3d& p_world);

// The sub-poses at which the exposure is sampled (mid-sample times along the path).
std::vector<mrpt::math::TPose2D> exposureSubPoses(
    const std::vector<mrpt::math::TPose2D>& T_world_body_exposure, int samples);

// The frame: CV_8UC1 (or CV_16UC1 / CV_8UC3 / CV_16UC3 per effects). Throws
// std::invalid_argument for an empty exposure, non-positive samples or sigma, vignetting
// outside [0, 1], (with blooming) a non-positive full well, or a rolling shutter camera
// without FrameScene::T_world_body_at.
cv::Mat renderFrame(const data::CameraModel&, const data::Platform&, const FrameScene&,
                    const CameraEffects&, std::mt19937& rng);

// Blooming of a CV_32FC1 charge image at full_well_dn (the model above), in place.
void bloom(cv::Mat& charge_f32, double full_well_dn);

// The vignetting gain V of every pixel (CV_32FC1, camera image size) for strength a.
cv::Mat vignettingGain(const data::CameraModel&, double strength);

// Renders the platform's AprilTag (marker apriltag) into a CV_32FC1 image at the given
// sub-poses (each weighted equally), as renderFrame does. Throws std::invalid_argument
// without an apriltag entry.
void addAprilTag(cv::Mat& image_f32, const data::CameraModel&, const data::Platform&,
                 const std::vector<mrpt::math::TPose2D>& T_world_body_sub_poses, const CameraEffects&);

// The family's tag image (tag36h11): CV_8UC1, total_width^2 cells, 255 white, 0 black.
cv::Mat aprilTagCells(int id);

// Adds one pixel-integrated Gaussian spot to a CV_32FC1 image (cost ~ spot area).
void addSpot(cv::Mat& image_f32, const Eigen::Vector2d& centre_px, double sigma_px, double peak);

// A chessboard seen by the camera (for camera-calib tests). Board frame: origin at the first
// inner corner, x along the inner_cols corners, y along the inner_rows, z = board normal;
// squares of square_m, plus a white margin of one square; outside the board `surround`.
// Each pixel averages supersample^2 samples (pixel-area integration); 8-bit, Gaussian noise.
struct BoardRender {
  int inner_cols = 9, inner_rows = 6;
  double square_m = 0.04;
  double black = 30, white = 220, surround = 110, noise_sigma = 2.0;  // DN
  int supersample = 3;
};
cv::Mat renderChessboard(const data::CameraModel& camera, const Eigen::Isometry3d& T_camera_board,
                         const BoardRender& board, std::mt19937& rng);

// A 640x480 ceiling camera about 3 m above the LED plane (led_height_m), looking down, tilted
// by a few degrees, with mild barrel distortion; a platform centred within +-0.9 m of the origin
// keeps its LEDs (defaultLedPositions) inside the frame.
data::CameraModel defaultCeilingCamera(double led_height_m = 0.3);

// A clearly scalene LED triangle in the body frame [m] (rows: LED 1..3).
Eigen::Matrix<double, 3, 2> defaultLedPositions();

}  // namespace omniloc::render
