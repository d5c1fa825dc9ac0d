// AprilTagTracker on rendered frames of known truth (render::addAprilTag: pixel-area integrated
// tag36h11, 0.8 px optical blur, 2 DN noise, default 640x480 ceiling camera 3 m above the tag).
#include <omniloc/data/error.h>
#include <omniloc/render/camera_render.h>
#include <omniloc/vision/apriltag_tracker.h>
#include <omniloc/vision/pose_tracker.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace omniloc::vision {
namespace {

constexpr double kHeight = 0.3;

data::Platform tagPlatform(int id = 0) {
  data::Platform p;
  p.led_height_m = kHeight;
  p.marker = data::MarkerKind::kAprilTag;
  data::AprilTagMarker tag;
  tag.id = id;
  tag.size_m = 0.24;
  tag.centre_body_m = {0.02, -0.01};
  tag.yaw_rad = 0.2;
  p.apriltag = tag;
  return p;
}

// Random poses with the tag inside the frame, optionally moving during the 8 ms exposure.
struct Frame {
  mrpt::math::TPose2D T_world_body;
  cv::Mat image;
};
std::vector<Frame> renderFrames(const data::Platform& platform, int n, double speed_mps, uint32_t seed,
                                render::CameraEffects fx = {}) {
  const data::CameraModel camera = render::defaultCeilingCamera(kHeight);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-0.8, 0.8), uy(-0.6, 0.6), uphi(-M_PI, M_PI);
  std::vector<Frame> out;
  for (int k = 0; k < n; ++k) {
    const mrpt::math::TPose2D T(ux(rng), uy(rng), uphi(rng));
    const double heading = uphi(rng), half = 0.5 * 0.008;
    render::FrameScene scene;
    const double vx = speed_mps * std::cos(heading), vy = speed_mps * std::sin(heading), w = speed_mps / 0.3;
    scene.T_world_body_exposure = {{T.x - vx * half, T.y - vy * half, T.phi - w * half}, T,
                                   {T.x + vx * half, T.y + vy * half, T.phi + w * half}};
    out.push_back({T, render::renderFrame(camera, platform, scene, fx, rng).clone()});
  }
  return out;
}

Eigen::Vector2d cornerPixel(const data::Platform& p, const mrpt::math::TPose2D& T, int k) {
  const Eigen::Vector2d b = p.apriltag->cornersBody().row(k).transpose();
  const double c = std::cos(T.phi), s = std::sin(T.phi);
  return render::projectWorldPoint(render::defaultCeilingCamera(kHeight),
                                   {T.x + c * b.x() - s * b.y(), T.y + s * b.x() + c * b.y(), kHeight});
}

// libapriltag's corners, shifted into OpenCV's pixel convention and ordered as cornersBody,
// land on the projections of the body corners: no bias, a noise that sets corner_sigma_px.
TEST(AprilTag, CornerOrderMatchesCornersBody) {
  const data::Platform platform = tagPlatform();
  AprilTagDetector detector;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  double se = 0, min_margin = 1e9;
  int n = 0;
  for (const Frame& f : renderFrames(platform, 60, 0.0, 3)) {
    const std::vector<AprilTagDetection> found = detector.detect(f.image);
    ASSERT_EQ(found.size(), 1u);
    EXPECT_EQ(found[0].id, 0);
    EXPECT_EQ(found[0].hamming, 0);
    min_margin = std::min(min_margin, found[0].decision_margin);
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector2d e = found[0].corners_px[static_cast<size_t>(k)] - cornerPixel(platform, f.T_world_body, k);
      ASSERT_LT(e.norm(), 1.0) << "corner " << k;  // a wrong order is tens of pixels off
      sum += e, se += e.squaredNorm(), ++n;
    }
  }
  const Eigen::Vector2d bias = sum / n;
  const double rms_per_axis = std::sqrt(se / (2 * n));
  std::printf("[apriltag] corners: bias (%.4f, %.4f) px, rms per axis %.4f px over %d corners; decision margin >= %.1f\n",
              bias.x(), bias.y(), rms_per_axis, n, min_margin);
  EXPECT_LT(bias.norm(), 0.008);      // measured 0.0046 px (the -0.5 px shift undone: 0.71 px)
  EXPECT_LT(rms_per_axis, 0.037);     // measured 0.0315 px
  EXPECT_GT(min_margin, AprilTagOptions{}.min_decision_margin);
}

struct PoseErrors {
  double position_rms_m = 0, heading_rms_rad = 0, nees = 0;
  int posed = 0;
};
PoseErrors poseErrors(const data::Platform& platform, const std::vector<Frame>& frames, const TrackerOptions& o = {}) {
  AprilTagTracker tracker(render::defaultCeilingCamera(kHeight), platform, o);
  PoseErrors e;
  double t = 0;
  for (const Frame& f : frames) {
    const TrackResult r = tracker.track(f.image, t += 1.0 / 30);
    if (!r.has_pose()) continue;
    EXPECT_EQ(r.status, TrackStatus::kAprilTag);
    EXPECT_EQ(r.marker_corners_px.size(), 4u);
    const Eigen::Vector3d d(r.T_world_body.x - f.T_world_body.x, r.T_world_body.y - f.T_world_body.y,
                            std::remainder(r.T_world_body.phi - f.T_world_body.phi, 2 * M_PI));
    e.position_rms_m += d.head<2>().squaredNorm();
    e.heading_rms_rad += d.z() * d.z();
    e.nees += d.dot(r.covariance.inverse() * d);
    ++e.posed;
  }
  e.position_rms_m = std::sqrt(e.position_rms_m / e.posed);
  e.heading_rms_rad = std::sqrt(e.heading_rms_rad / e.posed);
  e.nees /= e.posed;
  return e;
}

// The pose of single frames at known random poses, at rest and moving at 0.3 m/s (and 1 rad/s)
// during the 8 ms exposure; the covariance's NEES (mean d^T C^-1 d of (x, y, phi), 3 when C is
// right) sets AprilTagOptions::corner_sigma_px.
TEST(AprilTag, PoseOnRenderedFramesAgainstTruth) {
  const data::Platform platform = tagPlatform();
  struct Case {
    double speed_mps, max_position_rms_m, max_heading_rms_deg;
  };
  for (const Case c : {Case{0.0, 0.098e-3, 0.040}, Case{0.3, 0.09e-3, 0.034}}) {
    const std::vector<Frame> frames = renderFrames(platform, 100, c.speed_mps, 11);
    const PoseErrors e = poseErrors(platform, frames);
    std::printf("[apriltag] %.1f m/s: %d/%zu posed, position rms %.4f mm, heading rms %.4f deg, NEES %.2f\n",
                c.speed_mps, e.posed, frames.size(), 1e3 * e.position_rms_m, e.heading_rms_rad * 180 / M_PI, e.nees);
    EXPECT_EQ(e.posed, static_cast<int>(frames.size()));
    // Measured (seed 11): 0.0812 mm, 0.0337 deg, NEES 3.14 at rest; 0.0742 mm, 0.0283 deg, NEES 2.40 moving.
    EXPECT_LT(e.position_rms_m, c.max_position_rms_m);
    EXPECT_LT(e.heading_rms_rad * 180 / M_PI, c.max_heading_rms_deg);
    EXPECT_GT(e.nees, 2.0);
    EXPECT_LT(e.nees, 4.0);
  }
}

// 16-bit and BGR frames: the same poses as the 8-bit gray ones (BGR: identical; 16-bit: the
// noise rounded finer, within the pose noise).
TEST(AprilTag, SixteenBitAndBgrFramesGiveThePose) {
  const data::Platform platform = tagPlatform();
  render::CameraEffects fx16;
  fx16.sixteen_bit = true;
  render::CameraEffects bgr;
  bgr.colour = true;
  const std::vector<Frame> gray = renderFrames(platform, 10, 0.0, 5), wide = renderFrames(platform, 10, 0.0, 5, fx16),
                           colour = renderFrames(platform, 10, 0.0, 5, bgr);
  AprilTagTracker a(render::defaultCeilingCamera(kHeight), platform), b(render::defaultCeilingCamera(kHeight), platform),
      c(render::defaultCeilingCamera(kHeight), platform);
  for (size_t k = 0; k < gray.size(); ++k) {
    ASSERT_EQ(wide[k].image.type(), CV_16UC1);
    ASSERT_EQ(colour[k].image.type(), CV_8UC3);
    const double t = 0.1 * static_cast<double>(k + 1);
    const TrackResult g = a.track(gray[k].image, t), w = b.track(wide[k].image, t), col = c.track(colour[k].image, t);
    ASSERT_TRUE(g.has_pose() && w.has_pose() && col.has_pose()) << g.reason << w.reason << col.reason;
    EXPECT_EQ(col.T_world_body.x, g.T_world_body.x);
    EXPECT_EQ(col.T_world_body.phi, g.T_world_body.phi);
    EXPECT_NEAR(w.T_world_body.x, gray[k].T_world_body.x, 0.5e-3);
    EXPECT_NEAR(w.T_world_body.y, gray[k].T_world_body.y, 0.5e-3);
    EXPECT_NEAR(w.T_world_body.phi, gray[k].T_world_body.phi, 0.2 * M_PI / 180);
  }
}

// Only the configured id counts; a frame without the tag gives no pose and says why.
TEST(AprilTag, OtherIdsAndEmptyFramesGiveNoPose) {
  const data::Platform platform = tagPlatform(0);
  const std::vector<Frame> frames = renderFrames(platform, 2, 0.0, 9);
  AprilTagTracker other(render::defaultCeilingCamera(kHeight), tagPlatform(5));
  const TrackResult r = other.track(frames[0].image, 0.0);
  EXPECT_FALSE(r.has_pose());
  EXPECT_EQ(r.reason, "tag 5 not found (1 other tags)");
  EXPECT_TRUE(r.marker_corners_px.empty());
  const cv::Mat empty(480, 640, CV_8U, cv::Scalar(15));
  const TrackResult e = other.track(empty, 0.1);
  EXPECT_FALSE(e.has_pose());
  EXPECT_EQ(e.reason, "tag 5 not found (0 other tags)");
  EXPECT_THROW(other.track(empty, 0.1), std::invalid_argument);  // time must increase
  // A platform whose tag is 10 % larger than the one seen: the chi2 gate rejects the fit.
  data::Platform wrong = platform;
  wrong.apriltag->size_m *= 1.1;
  AprilTagTracker big(render::defaultCeilingCamera(kHeight), wrong);
  const TrackResult w = big.track(frames[1].image, 0.0);
  EXPECT_FALSE(w.has_pose());
  EXPECT_EQ(w.reason.rfind("tag corners do not fit the tag's size", 0), 0u) << w.reason;
}

// Consecutive frames of a moving platform: after the first frame the tag is found in the window
// around its last pixels (no full search), with the same accuracy as full-frame detection.
TEST(AprilTag, TracksInAWindowAroundTheLastPose) {
  const data::Platform platform = tagPlatform();
  const data::CameraModel camera = render::defaultCeilingCamera(kHeight);
  AprilTagTracker tracker(camera, platform);
  std::mt19937 rng(4);
  const render::CameraEffects fx;
  int windowed = 0;
  double se = 0;
  const int n = 30;
  for (int k = 0; k < n; ++k) {
    const double t = k / 30.0;
    auto at = [](double s) { return mrpt::math::TPose2D(-0.6 + 0.5 * s, 0.3 * std::sin(s), 0.2 + 1.0 * s); };
    render::FrameScene scene;
    scene.T_world_body_exposure = {at(t - 0.004), at(t), at(t + 0.004)};
    const TrackResult r = tracker.track(render::renderFrame(camera, platform, scene, fx, rng), t);
    ASSERT_TRUE(r.has_pose()) << k << ": " << r.reason;
    windowed += !r.full_search;
    se += std::pow(r.T_world_body.x - at(t).x, 2) + std::pow(r.T_world_body.y - at(t).y, 2);
  }
  EXPECT_EQ(windowed, n - 1);
  EXPECT_LT(std::sqrt(se / n), 0.2e-3);
}

// libapriltag's own corners carry a bias that depends on the tag's heading against the pixel
// grid (0.7 mm with the edges along it); refineTagCorners removes it. Tag at fixed headings,
// 40 static frames each, position rms with and without the refinement.
TEST(AprilTag, RefinedCornersAtEveryHeading) {
  const data::CameraModel camera = render::defaultCeilingCamera(kHeight);
  for (const double yaw : {0.0, 0.05, 0.2, M_PI / 4}) {
    data::Platform p = tagPlatform();
    p.apriltag->yaw_rad = yaw;
    p.apriltag->centre_body_m.setZero();
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> ux(-0.6, 0.6), uy(-0.5, 0.5);
    TrackerOptions plain;
    plain.apriltag.refine_corners = false;
    double se_refined = 0, se_plain = 0;
    const int n = 40;
    for (int k = 0; k < n; ++k) {
      const mrpt::math::TPose2D T(ux(rng), uy(rng), 0.0);
      render::FrameScene scene;
      scene.T_world_body_exposure = {T};
      const cv::Mat image = render::renderFrame(camera, p, scene, render::CameraEffects{}, rng);
      const TrackResult r = AprilTagTracker(camera, p).track(image, 0.0);
      const TrackResult q = AprilTagTracker(camera, p, plain).track(image, 0.0);
      ASSERT_TRUE(r.has_pose() && q.has_pose()) << r.reason << q.reason;
      se_refined += std::pow(r.T_world_body.x - T.x, 2) + std::pow(r.T_world_body.y - T.y, 2);
      se_plain += std::pow(q.T_world_body.x - T.x, 2) + std::pow(q.T_world_body.y - T.y, 2);
    }
    const double refined = std::sqrt(se_refined / n), unrefined = std::sqrt(se_plain / n);
    std::printf("[apriltag] tag heading %.3f rad: position rms %.4f mm refined, %.4f mm libapriltag's corners\n", yaw,
                1e3 * refined, 1e3 * unrefined);
    EXPECT_LT(refined, 0.1e-3);  // measured 0.071-0.085 mm
    EXPECT_LT(refined, 1.05 * unrefined);  // never worse (at 45 deg: 0.085 against 0.088 mm)
    if (yaw == 0.0) {
      EXPECT_GT(unrefined, 4 * refined);  // measured 0.71 against 0.085 mm
    }
  }
}

// makePoseTracker follows platform.yaml's marker.
TEST(AprilTag, MakePoseTrackerPicksByMarker) {
  const data::CameraModel camera = render::defaultCeilingCamera(kHeight);
  data::Platform p = tagPlatform();
  EXPECT_EQ(makePoseTracker(camera, p)->marker(), "apriltag");
  p.led_positions_body_m = render::defaultLedPositions();
  p.marker = data::MarkerKind::kLeds;
  EXPECT_EQ(makePoseTracker(camera, p)->marker(), "leds");
  p.marker = data::MarkerKind::kAprilTag;
  p.apriltag.reset();
  try {
    makePoseTracker(camera, p);
    ADD_FAILURE() << "no throw";
  } catch (const data::InputError& e) {
    EXPECT_STREQ(e.what(), "platform.yaml: apriltag: missing: needed to track the AprilTag");
  }
}

}  // namespace
}  // namespace omniloc::vision
