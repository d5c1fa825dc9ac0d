#include <omniloc/render/camera_render.h>
#include <omniloc/vision/tracker.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sequence.h"

namespace omniloc::vision {
namespace {

using test::ledPlatform;
using test::sceneAt;
using test::truthAt;

double headingErrorDeg(const mrpt::math::TPose2D& a, const mrpt::math::TPose2D& b) {
  return std::abs(std::remainder(a.phi - b.phi, 2 * M_PI)) * 180 / M_PI;
}
double positionError(const mrpt::math::TPose2D& a, const mrpt::math::TPose2D& b) {
  return std::hypot(a.x - b.x, a.y - b.y);
}

// Every heading and every brightness order of the LEDs (so every detection order): a fresh
// tracker identifies the triangle and recovers the pose from one frame.
TEST(Tracker, IdentifiesEveryRotationAndPermutation) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  data::Platform platform = ledPlatform();
  const Eigen::Matrix<double, 3, 2> leds = *platform.led_positions_body_m;
  std::array<int, 3> order{0, 1, 2};
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  int frames = 0;
  do {
    for (int k = 0; k < 24; ++k) {
      // brightness of LED i set by its rank in `order`: render each LED with its own peak
      const mrpt::math::TPose2D truth(u(rng), u(rng), std::remainder(k * M_PI / 12 + 0.1, 2 * M_PI));
      cv::Mat img(camera.image_height, camera.image_width, CV_32F, cv::Scalar(15));
      for (int led = 0; led < 3; ++led)
        render::addSpot(img, render::projectWorldPoint(camera, render::ledWorld(platform, truth, led)), 1.3,
                        120 + 40 * order[static_cast<size_t>(led)]);
      cv::Mat noise(img.size(), CV_32F);
      cv::RNG(static_cast<uint64_t>(frames) + 1).fill(noise, cv::RNG::NORMAL, 0, 2.0);
      img += noise;
      cv::Mat frame;
      img.convertTo(frame, CV_8U);
      LedTracker tracker(camera, platform);
      const TrackResult r = tracker.track(frame, 0.0);
      ++frames;
      ASSERT_EQ(r.status, TrackStatus::kThreeLeds) << r.reason;
      EXPECT_LT(positionError(r.T_world_body, truth), 2e-4);
      EXPECT_LT(headingErrorDeg(r.T_world_body, truth), 0.05);
      for (int led = 0; led < 3; ++led)
        EXPECT_LT((r.led_px[static_cast<size_t>(led)] -
                   render::projectWorldPoint(camera, render::ledWorld(platform, truth, led))).norm(), 0.1);
    }
  } while (std::next_permutation(order.begin(), order.end()));
  EXPECT_EQ(frames, 6 * 24);
  (void)leds;
}

// A mirrored copy of the triangle (distractors) gives no pose; so does a second, congruent
// triangle without a track (ambiguous); with a track, motion consistency picks the platform.
TEST(Tracker, MirroredAndDuplicateTrianglesGiveNoWrongPose) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(6);
  const mrpt::math::TPose2D truth(0.3, 0.2, 0.5), other(-0.4, -0.3, 2.0);
  {
    render::FrameScene s;
    s.T_world_body_exposure = {truth};
    s.led_visible = {false, false, false};
    for (int led = 0; led < 3; ++led) {
      Eigen::Vector3d p = render::ledWorld(platform, truth, led);
      p.y() = -p.y();  // mirror image
      s.distractors_world.push_back(p);
    }
    LedTracker tracker(camera, platform);
    const TrackResult r = tracker.track(render::renderFrame(camera, platform, s, fx, rng), 0.0);
    EXPECT_FALSE(r.has_pose());
    EXPECT_FALSE(r.reason.empty());
  }
  render::FrameScene s;
  s.T_world_body_exposure = {truth};
  for (int led = 0; led < 3; ++led) s.distractors_world.push_back(render::ledWorld(platform, other, led));
  LedTracker fresh(camera, platform);
  const TrackResult r0 = fresh.track(render::renderFrame(camera, platform, s, fx, rng), 0.0);
  EXPECT_FALSE(r0.has_pose());
  EXPECT_EQ(r0.reason, "ambiguous: two LED assignments fit");
  // Establish the track, then let the copy appear: the tracker stays on the platform.
  LedTracker tracker(camera, platform);
  render::FrameScene clean;
  clean.T_world_body_exposure = {truth};
  ASSERT_TRUE(tracker.track(render::renderFrame(camera, platform, clean, fx, rng), 0.0).has_pose());
  for (int i = 1; i < 5; ++i) {
    const TrackResult r = tracker.track(render::renderFrame(camera, platform, s, fx, rng), i / 30.0);
    ASSERT_TRUE(r.has_pose()) << r.reason;
    EXPECT_LT(positionError(r.T_world_body, truth), 2e-4);
  }
  // Even a full search (track older than the window allows) keeps to the platform.
  const TrackResult far = tracker.track(render::renderFrame(camera, platform, s, fx, rng), 0.4);
  ASSERT_TRUE(far.has_pose()) << far.reason;
  EXPECT_TRUE(far.full_search);
  EXPECT_LT(positionError(far.T_world_body, truth), 2e-4);
}

struct SequenceReport {
  int delivered = 0, poses = 0, two_led = 0, full_searches = 0, one_hidden = 0, one_hidden_posed = 0;
  double ate_rmse_m = 0, heading_rmse_deg = 0, max_error_m = 0, max_heading_deg = 0;
  int baseline_poses = 0;
  double baseline_ate_rmse_m = 0, baseline_heading_rmse_deg = 0;
  // Three-LED frames: rms error and the rms of the per-frame Cramer-Rao bound (cramer_rao.h).
  int bounded = 0;
  double three_led_ate_rmse_m = 0, three_led_heading_rmse_rad = 0, crb_position_m = 0, crb_heading_rad = 0;
};

// The plain OpenCV reference: threshold at 60 DN, connected components, centroid of each
// component weighted by the intensity above the threshold; identities given for free from the truth (nearest projection),
// unweighted pose fit; a pose only when all three LEDs are found.
std::optional<mrpt::math::TPose2D> plainBaseline(const cv::Mat& frame, const PlaneCamera& pc,
                                                 const data::Platform& platform, const mrpt::math::TPose2D& truth) {
  thread_local cv::Mat bin, labels, stats, centroids, tz;  // reused: fresh buffers page-fault
  cv::threshold(frame, bin, 60, 255, cv::THRESH_BINARY);
  cv::subtract(frame, cv::Scalar(60), tz);  // saturates at 0
  const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids);
  std::vector<LedObservation> obs;
  for (int led = 0; led < 3; ++led) {
    const Eigen::Vector2d want = render::projectWorldPoint(pc.model(), render::ledWorld(platform, truth, led));
    for (int i = 1; i < n; ++i) {
      const cv::Rect box(stats.at<int>(i, 0), stats.at<int>(i, 1), stats.at<int>(i, 2), stats.at<int>(i, 3));
      const cv::Moments m = cv::moments(tz(box));
      if (m.m00 <= 0) continue;
      const Eigen::Vector2d c(box.x + m.m10 / m.m00, box.y + m.m01 / m.m00);
      if ((c - want).norm() > 3) continue;
      obs.push_back({led, *pc.pixelToPlane(c), 1e-8 * Eigen::Matrix2d::Identity()});
    }
  }
  if (obs.size() != 3) return std::nullopt;
  const auto fit = fitPose(*platform.led_positions_body_m, obs);
  if (!fit) return std::nullopt;
  return fit->T_world_body;
}

// 20 s at 30 fps with noise, 8 ms motion blur, distortion and a tilted camera; one LED occluded
// for two episodes, 15 frames dropped, two static reflections and a wandering distractor.
SequenceReport runSequence(bool sixteen_bit, uint32_t seed) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  fx.sixteen_bit = sixteen_bit;
  fx.reflections_world = {{0.9, 0.7, 0.0}, {-0.8, 0.2, 1.0}};
  std::mt19937 rng(seed);
  TrackerOptions options;
  options.cramer_rao = true;  // adds the bound; the poses are the same
  LedTracker tracker(camera, platform, options);
  SequenceReport rep;
  double se = 0, sh = 0;
  for (int k = 0; k < 600; ++k) {
    if (k >= 200 && k < 215) continue;  // dropped
    const double t = k / 30.0;
    render::FrameScene s = sceneAt(t);
    if (k >= 100 && k < 130) s.led_visible[1] = false;
    if (k >= 300 && k < 320) s.led_visible[2] = false;
    if (k >= 400 && k < 440) {
      const double a = 0.2 * (k - 400);
      s.distractors_world.push_back({0.8 * std::cos(a), 0.6 * std::sin(a), 0.3});
    }
    const cv::Mat frame = render::renderFrame(camera, platform, s, fx, rng);
    const TrackResult r = tracker.track(frame, t);
    ++rep.delivered;
    if (!sixteen_bit)
      if (const auto b = plainBaseline(frame, tracker.camera(), platform, truthAt(t))) {
        ++rep.baseline_poses;
        rep.baseline_ate_rmse_m += std::pow(positionError(*b, truthAt(t)), 2);
        rep.baseline_heading_rmse_deg += std::pow(headingErrorDeg(*b, truthAt(t)), 2);
      }
    const bool hidden = !(s.led_visible[0] && s.led_visible[1] && s.led_visible[2]);
    rep.one_hidden += hidden;
    rep.full_searches += r.full_search;
    if (!r.has_pose()) continue;
    ++rep.poses;
    rep.one_hidden_posed += hidden;
    rep.two_led += r.status == TrackStatus::kTwoLeds;
    const double e = positionError(r.T_world_body, truthAt(t)), h = headingErrorDeg(r.T_world_body, truthAt(t));
    se += e * e, sh += h * h;
    if (r.status == TrackStatus::kThreeLeds && r.pose_bound) {
      ++rep.bounded;
      rep.three_led_ate_rmse_m += e * e, rep.three_led_heading_rmse_rad += std::pow(h * std::numbers::pi / 180, 2);
      rep.crb_position_m += (*r.pose_bound)(0, 0) + (*r.pose_bound)(1, 1), rep.crb_heading_rad += (*r.pose_bound)(2, 2);
    }
    rep.max_error_m = std::max(rep.max_error_m, e);
    rep.max_heading_deg = std::max(rep.max_heading_deg, h);
  }
  if (rep.baseline_poses > 0) {
    rep.baseline_ate_rmse_m = std::sqrt(rep.baseline_ate_rmse_m / rep.baseline_poses);
    rep.baseline_heading_rmse_deg = std::sqrt(rep.baseline_heading_rmse_deg / rep.baseline_poses);
    fmt::print("plain threshold + centroid baseline: {}/{} frames posed, ATE rmse {:.4f} mm, heading rmse {:.4f} deg\n",
               rep.baseline_poses, rep.delivered, rep.baseline_ate_rmse_m * 1e3, rep.baseline_heading_rmse_deg);
  }
  rep.ate_rmse_m = std::sqrt(se / rep.poses);
  rep.heading_rmse_deg = std::sqrt(sh / rep.poses);
  for (double* v : {&rep.three_led_ate_rmse_m, &rep.three_led_heading_rmse_rad, &rep.crb_position_m, &rep.crb_heading_rad})
    *v = std::sqrt(*v / std::max(rep.bounded, 1));
  fmt::print("{}-bit, {} three-LED frames: ATE rmse {:.4f} mm against the Cramer-Rao bound {:.4f} mm ({:.2f}x), heading "
             "{:.4f} against {:.4f} deg ({:.2f}x)\n",
             sixteen_bit ? 16 : 8, rep.bounded, 1e3 * rep.three_led_ate_rmse_m, 1e3 * rep.crb_position_m,
             rep.three_led_ate_rmse_m / rep.crb_position_m, rep.three_led_heading_rmse_rad * 180 / std::numbers::pi,
             rep.crb_heading_rad * 180 / std::numbers::pi, rep.three_led_heading_rmse_rad / rep.crb_heading_rad);
  fmt::print("{}-bit: {}/{} frames posed ({:.2f} %), {} from two LEDs, {}/{} one-hidden posed, "
             "{} full searches; ATE rmse {:.4f} mm (max {:.4f}), heading rmse {:.4f} deg (max {:.4f})\n",
             sixteen_bit ? 16 : 8, rep.poses, rep.delivered, 100.0 * rep.poses / rep.delivered,
             rep.two_led, rep.one_hidden_posed, rep.one_hidden, rep.full_searches,
             rep.ate_rmse_m * 1e3, rep.max_error_m * 1e3, rep.heading_rmse_deg, rep.max_heading_deg);
  return rep;
}

TEST(Tracker, RenderedSequenceMeetsAcceptance) {
  for (bool sixteen : {false, true}) {
    const SequenceReport r = runSequence(sixteen, sixteen ? 22 : 21);
    // Measured: 585/585 posed; ATE rmse 0.0472 / 0.0460 mm (8 / 16 bit), max 0.130 / 0.123 mm,
    // heading rmse 0.0103 / 0.0097 deg. Bounds about 25 % above.
    EXPECT_GE(r.poses, 0.995 * r.delivered);
    EXPECT_EQ(r.one_hidden_posed, r.one_hidden);
    EXPECT_LT(r.ate_rmse_m, 0.06e-3);
    EXPECT_LT(r.heading_rmse_deg, 0.013);
    EXPECT_LT(r.max_error_m, 0.17e-3);  // no pose from a distractor or a reflection
    // At the Cramer-Rao bound of the image model on three-LED frames (measured 1.02 / 1.03 in
    // position, 1.02 / 0.99 in heading; 535 frames).
    EXPECT_GT(r.bounded, 500);
    EXPECT_LT(r.three_led_ate_rmse_m / r.crb_position_m, 1.15);
    EXPECT_LT(r.three_led_heading_rmse_rad / r.crb_heading_rad, 1.15);
    if (!sixteen) {  // the plain reference is less accurate and loses the occluded frames
      EXPECT_LT(r.ate_rmse_m, 0.8 * r.baseline_ate_rmse_m);
      EXPECT_LE(r.baseline_poses, r.delivered - r.one_hidden);
    }
  }
}

// Rolling shutter (20 ms readout, 4 ms exposure) on the figure-of-eight: the tracker that knows
// the readout (camera.yaml's rolling_shutter_readout_s) against its per-frame bound, and the
// same frames tracked as if the shutter were global.
TEST(Tracker, RollingShutterModelledReachesTheBound) {
  data::CameraModel global = render::defaultCeilingCamera(test::kLedHeight), rolling = global;
  rolling.rolling_shutter_readout_s = 0.02;
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(23);
  TrackerOptions options;
  options.cramer_rao = true;
  LedTracker modelled(rolling, platform, options), unmodelled(global, platform, options);
  struct Score {
    int n = 0;
    double e2 = 0, h2 = 0, b2 = 0, bh2 = 0;
  } m, u;
  auto add = [](Score& s, const TrackResult& r, const mrpt::math::TPose2D& truth) {
    if (r.status != TrackStatus::kThreeLeds || !r.pose_bound) return;
    ++s.n;
    s.e2 += std::pow(positionError(r.T_world_body, truth), 2);
    s.h2 += std::pow(headingErrorDeg(r.T_world_body, truth) * std::numbers::pi / 180, 2);
    s.b2 += (*r.pose_bound)(0, 0) + (*r.pose_bound)(1, 1), s.bh2 += (*r.pose_bound)(2, 2);
  };
  for (int k = 0; k < 300; ++k) {
    const double t = k / 30.0;
    render::FrameScene scene = sceneAt(t, 0.004);
    scene.T_world_body_at = [t](double dt) { return truthAt(t + dt); };
    scene.exposure_s = 0.004;
    const cv::Mat frame = render::renderFrame(rolling, platform, scene, fx, rng);
    add(m, modelled.track(frame, t), truthAt(t));
    add(u, unmodelled.track(frame, t), truthAt(t));
  }
  auto ratio = [](const Score& s, bool heading) { return std::sqrt((heading ? s.h2 : s.e2) / (heading ? s.bh2 : s.b2)); };
  fmt::print("rolling shutter 20 ms: modelled {} frames, ATE rmse {:.4f} mm = {:.2f} x bound, heading {:.2f} x; "
             "unmodelled {} frames, ATE rmse {:.4f} mm = {:.1f} x bound, heading {:.1f} x\n",
             m.n, 1e3 * std::sqrt(m.e2 / m.n), ratio(m, false), ratio(m, true), u.n, 1e3 * std::sqrt(u.e2 / u.n),
             ratio(u, false), ratio(u, true));
  // Measured: modelled 1.07 x the bound in position, 1.05 x in heading (issue 16 asks 2); as a
  // global shutter 19.9 x and 13.6 x (0.88 mm).
  EXPECT_GT(m.n, 290);
  EXPECT_LT(ratio(m, false), 1.3);
  EXPECT_LT(ratio(m, true), 1.3);
  EXPECT_GT(ratio(u, false), 15.0);
  EXPECT_GT(ratio(u, true), 10.0);
}

// Two LEDs hidden: no pose; the tracker recovers by full search when they come back, also after
// a blackout long enough to drop the track.
TEST(Tracker, TwoHiddenGiveNoPoseAndTheTrackRecovers) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(12);
  LedTracker tracker(camera, platform);
  int k = 0;
  auto frameAt = [&](int i, std::array<bool, 3> visible) {
    render::FrameScene s = sceneAt(i / 30.0);
    s.led_visible = visible;
    return tracker.track(render::renderFrame(camera, platform, s, fx, rng), i / 30.0);
  };
  for (; k < 10; ++k) ASSERT_TRUE(frameAt(k, {true, true, true}).has_pose());
  for (; k < 15; ++k) {
    const TrackResult r = frameAt(k, {false, true, false});
    EXPECT_FALSE(r.has_pose());
    EXPECT_FALSE(r.reason.empty());
  }
  for (; k < 20; ++k) {
    const TrackResult r = frameAt(k, {true, true, true});
    ASSERT_TRUE(r.has_pose()) << k << " " << r.reason;
    EXPECT_LT(positionError(r.T_world_body, truthAt(k / 30.0)), 2e-4);
  }
  for (; k < 60; ++k) EXPECT_FALSE(frameAt(k, {false, false, false}).has_pose());  // 1.3 s dark
  // One LED hidden right after the blackout: identities unknown, no pose...
  EXPECT_FALSE(frameAt(k++, {true, false, true}).has_pose());
  // ...until all three are seen again.
  const TrackResult back = frameAt(k++, {true, true, true});
  ASSERT_TRUE(back.has_pose()) << back.reason;
  EXPECT_TRUE(back.full_search);
  const TrackResult two = frameAt(k++, {true, false, true});
  ASSERT_EQ(two.status, TrackStatus::kTwoLeds) << two.reason;
  EXPECT_LT(positionError(two.T_world_body, truthAt((k - 1) / 30.0)), 3e-4);
}

// Random distractors anywhere (1-4 a frame) and random single-LED occlusion: every pose is the
// platform's (checked against truth), and most frames still get one.
TEST(Tracker, DistractorsNeverProduceAPose) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> ux(-1.2, 1.2), uy(-0.9, 0.9), uz(0.0, 0.6);
  std::uniform_int_distribution<int> count(1, 4), which(0, 5);
  LedTracker tracker(camera, platform);
  int posed = 0, frames = 0;
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    const double t = k / 30.0;
    render::FrameScene s = sceneAt(t);
    const int w = which(rng);
    if (w < 3 && k > 5) {
      s.led_visible[static_cast<size_t>(w)] = false;
      // and a spot 1-4 cm from the hidden LED, inside its tracking window
      const double a = 2 * M_PI * ux(rng), d = 0.01 + 0.0125 * (ux(rng) + 1.2);
      s.distractors_world.push_back(render::ledWorld(platform, truthAt(t), w) +
                                    Eigen::Vector3d(d * std::cos(a), d * std::sin(a), 0));
    }
    for (int i = count(rng); i > 0; --i) s.distractors_world.push_back({ux(rng), uy(rng), uz(rng)});
    const TrackResult r = tracker.track(render::renderFrame(camera, platform, s, fx, rng), t);
    ++frames;
    if (!r.has_pose()) {
      fmt::print("frame {}: no pose ({}{})\n", k, r.reason, r.full_search ? ", full search" : "");
      continue;
    }
    ++posed;
    worst = std::max(worst, positionError(r.T_world_body, truthAt(t)));
  }
  fmt::print("distractors: {}/{} frames posed, worst position error {:.4f} mm\n", posed, frames, worst * 1e3);
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(posed, 0.9 * frames);
}

// A distractor merged with a visible LED (0.5-1.5 px apart) biases that spot's centre by up
// to a pixel; its flux gives it away, and the pose comes from the other two LEDs.
TEST(Tracker, DistractorMergedWithAnLedIsNotUsed) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(41);
  for (double d_px : {0.5, 1.0, 1.5}) {
    LedTracker tracker(camera, platform);
    double worst = 0;
    for (int k = 0; k < 40; ++k) {
      const double t = k / 30.0;
      render::FrameScene s = sceneAt(t);
      if (k >= 10) {
        const double d = d_px * 3.0 / 525, a = 0.3 * k;
        s.distractors_world.push_back(render::ledWorld(platform, truthAt(t), 0) +
                                      Eigen::Vector3d(d * std::cos(a), d * std::sin(a), 0));
      }
      const TrackResult r = tracker.track(render::renderFrame(camera, platform, s, fx, rng), t);
      ASSERT_TRUE(r.has_pose()) << d_px << " px, frame " << k << ": " << r.reason;
      if (k < 10) continue;
      EXPECT_FALSE(r.led_used[0]) << d_px << " px, frame " << k;
      worst = std::max(worst, positionError(r.T_world_body, truthAt(t)));
    }
    EXPECT_LT(worst, 3e-4) << d_px;
  }
}

// A common brightness change (gain 1 -> 0.6 -> 1.3 between frames) is not contamination.
TEST(Tracker, GainChangesKeepAllThreeLeds) {
  const data::CameraModel camera = render::defaultCeilingCamera(test::kLedHeight);
  const data::Platform platform = ledPlatform();
  render::CameraEffects fx;
  std::mt19937 rng(43);
  LedTracker tracker(camera, platform);
  for (int k = 0; k < 30; ++k) {
    fx.gain = k < 10 ? 1.0 : k < 20 ? 0.6 : 1.3;
    const TrackResult r = tracker.track(render::renderFrame(camera, platform, sceneAt(k / 30.0), fx, rng), k / 30.0);
    EXPECT_EQ(r.status, TrackStatus::kThreeLeds) << k << " " << r.reason;
  }
}

}  // namespace
}  // namespace omniloc::vision
