// Issue 16: simulated recordings with the camera effects of render::CameraEffects (saturated
// LEDs, blur, noise, blooming, vignetting, MJPG), tracked by the library path of `omniloc track`
// (vision::trackVideo) and scored against the simulator's truth per frame (alignment none,
// interpolated association) against the per-frame Cramér-Rao bound.
// The bound here is the TRUE one: vision::spotCentreBound of the image model with the
// simulator's parameters (peak x gain x vignetting at the LED's pixel, sigma, background, noise,
// full scale 255) at each LED's true pixel (exposure middle), through vision::poseBound at the
// true pose, for the LEDs the tracker used. The tracker's own bound (TrackResult::pose_bound,
// the `omniloc track --log` crb_* columns) is computed from the fitted spots and reported too:
// on clipped spots the Gaussian fit's residual carries the clipped core's misfit, which inflates
// it (3.8 times the true bound at 1.3 x full scale).
#include <omniloc/data/camera.h>
#include <omniloc/data/error.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/render/camera_render.h>
#include <omniloc/sim/simulator.h>
#include <omniloc/vision/cramer_rao.h>
#include <omniloc/vision/led_pose.h>
#include <omniloc/vision/track_video.h>
#include <omniloc/vision/video_reader.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <optional>
#include <utility>
#include <vector>
#include <numbers>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

namespace fs = std::filesystem;

// Ratios to the true bound asserted by the acceptance test. Measured (seeds 1-3, clipped pixels
// censored from 8 DN below full scale, detector.h): FFV1 ATE 1.23 / 1.02 / 1.09, heading 1.41 /
// 1.17 / 1.07; MJPG q90 against the uncompressed bound ATE 1.47 / 1.33 / 1.35, heading 1.55 /
// 1.38 / 1.44. Issue 16 asks for 1.5 (FFV1), asserted as it stands, and 2.5 (MJPG q90), asserted
// about 20 % above the measured figures. (With clipped pixels at face value: FFV1 1.74-1.97.)
constexpr double kAteBound = 1.5, kHeadingBound = 1.5, kAteBound90 = 1.8, kHeadingBound90 = 1.85;

struct Score {
  size_t frames = 0, posed = 0, bounded = 0;
  double ate_rms_m = 0, heading_rms_rad = 0;      // data::evaluate, all posed frames
  double crb_position_m = 0, crb_heading_rad = 0;  // sqrt of the mean true per-frame bound
  double tracker_crb_position_m = 0, tracker_crb_heading_rad = 0;  // the same of pose_bound
  double ate_ratio() const { return ate_rms_m / crb_position_m; }
  double heading_ratio() const { return heading_rms_rad / crb_heading_rad; }
};

// The true pose bound of frame k (see the top of the file) for the LEDs in `used`.
std::optional<Eigen::Matrix3d> trueBound(const sim::ScenarioConfig& c, const sim::SimResult& r,
                                         const data::CameraModel& camera, const vision::PlaneCamera& plane,
                                         const cv::Mat& vignetting, size_t k, const std::array<bool, 3>& used) {
  mrpt::math::TPose2D T_world_body;
  if (!data::interpolate(r.truth_1khz, r.frames.t_camera_s[k] + c.camera.time_offset_s, T_world_body)) return std::nullopt;
  std::array<Eigen::Matrix2d, 3> C;
  for (int led = 0; led < 3; ++led) {
    if (!used[static_cast<size_t>(led)]) continue;
    const Eigen::Vector2d px = render::projectWorldPoint(camera, render::ledWorld(c.nominal, T_world_body, led));
    const double v = vignetting.empty() ? 1.0
                                        : vignetting.at<float>(static_cast<int>(std::lround(px.y())),
                                                               static_cast<int>(std::lround(px.x())));
    const vision::SpotImageModel model{c.camera.gain * v * c.camera.led_peak_dn, c.camera.spot_sigma_px,
                                       c.camera.gain * v * render::CameraEffects{}.background, c.camera.noise_sigma,
                                       255.0};
    const std::optional<Eigen::Matrix2d> b = vision::spotCentreBound(model, px);
    if (!b) return std::nullopt;
    C[static_cast<size_t>(led)] = *b;
  }
  return vision::poseBound(plane, *c.nominal.led_positions_body_m, T_world_body, C, used);
}

// Writes the recording with its video into `dir` and tracks it as `omniloc track --time-offset`.
// `bound_of` (optional) gives the bound: the uncompressed recording's for MJPG.
// `tracker_edit` (optional) changes the tracker's options (diagnostics).
using TrackerEdit = std::function<void(vision::TrackerOptions&)>;
Score trackRecording(const sim::ScenarioConfig& c, const sim::SimResult& r, const fs::path& dir,
                     const sim::ScenarioConfig* bound_config = nullptr, const TrackerEdit& tracker_edit = {}) {
  sim::writeDataset(c, r, dir);
  sim::writeVideo(c, r, dir, false);
  const fs::path video = dir / "video.mkv";
  vision::TrackVideoOptions options;
  options.tracker.cramer_rao = true;
  if (tracker_edit) tracker_edit(options.tracker);
  options.time_offset_s = c.camera.time_offset_s;
  vision::TrackSummary summary;
  const data::CameraModel camera = data::readCamera(dir / "camera.yaml");
  const data::Trajectory poses =
      vision::trackVideo(video, data::readFrames(dir / "frames.csv"), dir / "frames.csv", camera, dir / "camera.yaml",
                         data::readPlatform(dir / "platform.yaml"), options, &summary);
  data::EvaluateOptions eval;
  eval.alignment = data::Alignment::kNone;
  eval.association = data::Association::kInterpolate;
  const data::EvaluationResult e = data::evaluate(r.groundtruth, poses, eval);
  Score s;
  s.frames = summary.frames;
  s.posed = poses.size();
  s.ate_rms_m = e.ate_m.rmse;
  s.heading_rms_rad = e.heading_deg.rmse * std::numbers::pi / 180;
  EXPECT_EQ(e.matched, s.posed);
  const sim::ScenarioConfig& bc = bound_config ? *bound_config : c;
  const vision::PlaneCamera plane(camera, c.nominal.led_height_m);
  const cv::Mat vignetting = bc.camera.vignetting > 0 ? render::vignettingGain(camera, bc.camera.vignetting) : cv::Mat();
  for (size_t k = 0; k < summary.results.size(); ++k) {
    const vision::TrackResult& t = summary.results[k];
    if (!t.has_pose()) continue;
    const std::optional<Eigen::Matrix3d> b = trueBound(bc, r, camera, plane, vignetting, k, t.led_used);
    EXPECT_TRUE(b && t.pose_bound) << "frame " << k;
    if (!b || !t.pose_bound) continue;
    ++s.bounded;
    s.crb_position_m += (*b)(0, 0) + (*b)(1, 1), s.crb_heading_rad += (*b)(2, 2);
    s.tracker_crb_position_m += (*t.pose_bound)(0, 0) + (*t.pose_bound)(1, 1);
    s.tracker_crb_heading_rad += (*t.pose_bound)(2, 2);
  }
  for (double* v : {&s.crb_position_m, &s.crb_heading_rad, &s.tracker_crb_position_m, &s.tracker_crb_heading_rad})
    *v = std::sqrt(*v / static_cast<double>(std::max<size_t>(s.bounded, 1)));
  return s;
}

std::string describe(const Score& s) {
  return fmt::format("{}/{} posed, ATE {:.4f} mm / bound {:.4f} mm = {:.2f} (tracker's bound {:.4f} mm), heading {:.4f} / "
                     "{:.4f} deg = {:.2f} (tracker's {:.4f})",
                     s.posed, s.frames, 1e3 * s.ate_rms_m, 1e3 * s.crb_position_m, s.ate_ratio(),
                     1e3 * s.tracker_crb_position_m, s.heading_rms_rad * 180 / std::numbers::pi,
                     s.crb_heading_rad * 180 / std::numbers::pi, s.heading_ratio(),
                     s.tracker_crb_heading_rad * 180 / std::numbers::pi);
}

// Issue 16's camera: LEDs at 1.3 x full scale, sigma 1.6 px, 4 ms exposure, 2.5 DN noise.
sim::ScenarioConfig issue16Scenario(uint64_t seed) {
  sim::ScenarioConfig c = sim::makeScenario("square", seed);
  c.camera.exposure_s = 0.004;
  c.camera.noise_sigma = 2.5;
  c.camera.led_peak_dn = 1.3 * 255;
  c.camera.spot_sigma_px = 1.6;
  c.duration_s = 9.0;
  return c;
}

// Issue 16's acceptance measured, seeds 1-3 on the first 9 s of `square` (about 266 frames each:
// a corner, reflections and a distractor, on some seeds a 0.6 s occlusion of a random LED): ATE
// and heading rms over the true per-frame bound on FFV1, and on MJPG at quality 90 over the
// uncompressed recording's bound (kAteBound ...: both meet issue 16's 1.5 and 2.5).
TEST(CameraEffects, SaturatedRecordingsAgainstTheBoundFfv1AndMjpg90) {
  for (uint64_t seed : {1, 2, 3}) {
    sim::ScenarioConfig c = issue16Scenario(seed);
    const sim::SimResult r = sim::simulate(c);
    test::TempDir ffv1_dir, mjpg_dir;
    const Score raw = trackRecording(c, r, ffv1_dir.path());
    const sim::ScenarioConfig uncompressed = c;
    c.camera.codec = sim::VideoCodec::kMjpg;
    c.camera.mjpg_quality = 90;
    const Score q90 = trackRecording(c, r, mjpg_dir.path(), &uncompressed);
    fmt::print("seed {}: FFV1 {}\n        MJPG q90 {}\n", seed, describe(raw), describe(q90));
    EXPECT_GE(raw.posed + 2, raw.frames);
    EXPECT_GE(q90.posed + 2, q90.frames);
    EXPECT_EQ(raw.bounded, raw.posed);
    EXPECT_LT(raw.ate_ratio(), kAteBound);
    EXPECT_LT(raw.heading_ratio(), kHeadingBound);
    EXPECT_LT(q90.ate_ratio(), kAteBound90);
    EXPECT_LT(q90.heading_ratio(), kHeadingBound90);
  }
}

// MJPG at a chosen quality: the JPEG frames shrink and the frames the tracker reads back from
// video.mkv depart further from the rendered ones as the quality drops; without MJPG the video
// decodes to the rendered frames exactly.
TEST(CameraEffects, MjpgQualityChangesTheError) {
  sim::ScenarioConfig c = issue16Scenario(4);
  c.duration_s = 2.0;  // 60 frames
  const sim::SimResult r = sim::simulate(c);
  const data::CameraModel camera = sim::simCamera(c);
  const sim::ScenarioConfig rendered_config = c;
  test::TempDir dir;
  // rms difference [DN] of video.mkv's frames (as the tracker reads them) from the rendered ones;
  // mean JPEG size of the frames.
  auto measure = [&](double& rms_dn, double& jpeg_bytes) {
    sim::writeVideo(c, r, dir.path(), false);
    vision::VideoReaderOptions options;
    options.tracking_image = true;
    vision::VideoReader reader(dir.path() / "video.mkv", r.frames.size(), options);
    cv::Mat frame;
    size_t k = 0, bytes = 0;
    double se = 0;
    while (reader.read(frame)) {
      const cv::Mat rendered = sim::renderSimFrame(rendered_config, r, camera, k++);
      EXPECT_EQ(frame.type(), CV_8UC1);
      const double e = cv::norm(frame, rendered, cv::NORM_L2);
      se += e * e;
      if (c.camera.codec == sim::VideoCodec::kMjpg) {  // video.mkv holds mjpgLuma's frames, losslessly
        size_t b = 0;
        EXPECT_EQ(cv::norm(sim::mjpgLuma(rendered, c.camera.mjpg_quality, &b), frame, cv::NORM_INF), 0.0);
        bytes += b;
      }
    }
    EXPECT_EQ(k, r.frames.size());
    rms_dn = std::sqrt(se / static_cast<double>(k * camera.image_width * camera.image_height));
    jpeg_bytes = static_cast<double>(bytes) / static_cast<double>(k);
  };
  double rms = 0, bytes = 0;
  measure(rms, bytes);
  EXPECT_EQ(rms, 0.0);
  c.camera.codec = sim::VideoCodec::kMjpg;
  double previous_rms = 0, previous_bytes = 1e9;
  // Measured rms error [DN] (seed 4, 60 frames; noise 2.5 DN): JPEG smooths the noise away.
  for (const auto& [quality, measured_rms] : {std::pair{95, 1.685}, {90, 2.111}, {75, 2.421}, {50, 2.621}}) {
    c.camera.mjpg_quality = quality;
    measure(rms, bytes);
    EXPECT_NEAR(rms, measured_rms, 0.1 * measured_rms) << quality;
    fmt::print("MJPG quality {}: {:.0f} bytes/frame, rms error {:.3f} DN, PSNR {:.1f} dB\n", quality, bytes, rms,
               20 * std::log10(255 / rms));
    EXPECT_GT(rms, previous_rms) << quality;
    EXPECT_LT(bytes, previous_bytes) << quality;
    previous_rms = rms, previous_bytes = bytes;
  }
}

// The camera keys of `omniloc sim --config` set CameraSimParams; bad values name file, line and key.
TEST(CameraEffects, ConfigKeysSetTheCameraAndReportBadValues) {
  test::TempDir dir;
  sim::ScenarioConfig c = sim::makeScenario("square", 1);
  const sim::CameraSimParams defaults = c.camera;
  EXPECT_EQ(defaults.codec, sim::VideoCodec::kFfv1);
  EXPECT_EQ(defaults.led_peak_dn, render::CameraEffects{}.led_peak);  // the renderer's defaults
  EXPECT_EQ(defaults.spot_sigma_px, render::CameraEffects{}.spot_sigma_px);
  EXPECT_EQ(defaults.gain, render::CameraEffects{}.gain);
  EXPECT_EQ(defaults.vignetting, render::CameraEffects{}.vignetting);
  EXPECT_EQ(defaults.blooming, render::CameraEffects{}.blooming);
  sim::applyConfigFile(c, dir.write("cam.yaml", "camera_exposure: 0.004\nled_peak: 331.5\nspot_sigma: 1.6\nblooming: 1\n"
                                                "vignetting: 0.5\ncamera_gain: 0.7\nvideo_codec: mjpg  # USB\n"
                                                "mjpg_quality: 75\n"));
  EXPECT_EQ(c.camera.exposure_s, 0.004);
  EXPECT_EQ(c.camera.led_peak_dn, 331.5);
  EXPECT_EQ(c.camera.spot_sigma_px, 1.6);
  EXPECT_TRUE(c.camera.blooming);
  EXPECT_EQ(c.camera.vignetting, 0.5);
  EXPECT_EQ(c.camera.gain, 0.7);
  EXPECT_EQ(c.camera.codec, sim::VideoCodec::kMjpg);
  EXPECT_EQ(c.camera.mjpg_quality, 75);
  auto error = [&](const std::string& text) {
    sim::ScenarioConfig d = sim::makeScenario("square", 1);
    try {
      sim::applyConfigFile(d, dir.write("bad.yaml", text));
    } catch (const data::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string bad = (dir.path() / "bad.yaml").string();
  EXPECT_EQ(error("\nvideo_codec: h264\n"), bad + ":2: video_codec: expected one of ffv1, mjpg, got \"h264\"");
  EXPECT_EQ(error("mjpg_quality: 90.5\n"), bad + ":1: mjpg_quality: expected an integer, got 90.5");
  EXPECT_EQ(error("bit_depth: 12\n"), bad + ":1: bit_depth: expected 8 or 16, got 12");
  EXPECT_EQ(error("blooming: 2\n"), bad + ":1: blooming: 2 outside [0, 1]");
  EXPECT_EQ(error("bit_depth: 16\nvideo_codec: mjpg\n"), bad + ":2: bit_depth: 16 with video_codec mjpg: JPEG frames are 8-bit");
}

// Defaults render as before the effect keys existed: renderSimFrame's frames are those of the
// CameraEffects the simulator used then (renderer defaults, the scenario's reflections and noise).
TEST(CameraEffects, DefaultKeysRenderAsBefore) {
  sim::ScenarioConfig c = sim::makeScenario("square", 7);
  c.duration_s = 1.0;
  const sim::SimResult r = sim::simulate(c);
  const data::CameraModel camera = sim::simCamera(c);
  for (size_t k = 0; k < r.frames.size(); k += 7) {
    render::CameraEffects fx;
    fx.reflections_world = c.camera.reflections_world;
    fx.noise_sigma = c.camera.noise_sigma;
    render::FrameScene scene;
    const int steps = static_cast<int>(std::lround(c.camera.exposure_s / c.dt_s));
    const double t = r.frames.t_camera_s[k] + c.camera.time_offset_s;
    for (int i = 0; i <= steps; ++i) {
      mrpt::math::TPose2D pose;
      ASSERT_TRUE(data::interpolate(r.truth_1khz, t - 0.5 * c.camera.exposure_s + c.camera.exposure_s * i / steps, pose));
      scene.T_world_body_exposure.push_back(pose);
    }
    for (const sim::Interval& o : r.occlusions)
      if (t >= o.t_start_s && t <= o.t_end_s) scene.led_visible[static_cast<size_t>(o.index - 1)] = false;
    scene.distractors_world = {sim::distractorWorld(c.camera, t)};
    std::seed_seq seq{static_cast<uint32_t>(c.seed), static_cast<uint32_t>(c.seed >> 32), static_cast<uint32_t>(k)};
    std::mt19937 rng(seq);
    const cv::Mat before = render::renderFrame(camera, c.nominal, scene, fx, rng);
    EXPECT_EQ(cv::norm(sim::renderSimFrame(c, r, camera, k), before, cv::NORM_INF), 0.0) << "frame " << k;
  }
}

// The effect-by-effect table of docs/vision.md "Camera effects" (seeds 1-3, each 9 s of
// `square`): run with --gtest_also_run_disabled_tests (about 3 minutes).
TEST(CameraEffects, DISABLED_EffectByEffectTable) {
  using Edit = std::function<void(sim::CameraSimParams&)>;
  struct Row {
    std::string name;
    Edit edit;
    TrackerEdit tracker = {};
  };
  const TrackerEdit face_value = [](vision::TrackerOptions& o) { o.detector.censor_clipped = false; };
  const TrackerEdit at_255 = [](vision::TrackerOptions& o) { o.detector.censor_margin_dn = 0; };
  const TrackerEdit wide = [](vision::TrackerOptions& o) { o.detector.fit_half = 4; };
  const Edit mjpg90 = [](sim::CameraSimParams& p) { p.codec = sim::VideoCodec::kMjpg, p.mjpg_quality = 90; };
  const std::vector<Row> rows = {
      {"baseline (peak 180, unclipped)", [](sim::CameraSimParams& p) { p.led_peak_dn = 180; }},
      {"saturation 1.3 x", [](sim::CameraSimParams&) {}},
      {"saturation 1.3 x, clipped pixels at face value (diagnostic)", [](sim::CameraSimParams&) {}, face_value},
      {"saturation 1.3 x, censored at 255 only (diagnostic)", [](sim::CameraSimParams&) {}, at_255},
      {"saturation 1.3 x, tracker fit window 9 x 9 (diagnostic)", [](sim::CameraSimParams&) {}, wide},
      {"saturation 1.3 x + blooming", [](sim::CameraSimParams& p) { p.blooming = true; }},
      {"saturation 2 x", [](sim::CameraSimParams& p) { p.led_peak_dn = 2 * 255; }},
      {"saturation 2 x + blooming", [](sim::CameraSimParams& p) { p.led_peak_dn = 2 * 255, p.blooming = true; }},
      {"saturation 1.3 x + vignetting 1", [](sim::CameraSimParams& p) { p.vignetting = 1; }},
      {"saturation 1.3 x + gain 0.7", [](sim::CameraSimParams& p) { p.gain = 0.7; }},
      {"saturation 1.3 x, MJPG q90", mjpg90},
      {"saturation 1.3 x, MJPG q90, clipped pixels at face value (diagnostic)", mjpg90, face_value},
      {"saturation 1.3 x, MJPG q90, censored at 255 only (diagnostic)", mjpg90, at_255},
      {"saturation 1.3 x, MJPG q75", [](sim::CameraSimParams& p) { p.codec = sim::VideoCodec::kMjpg, p.mjpg_quality = 75; }},
      {"all: 1.3 x, blooming, vignetting 1, MJPG q90", [](sim::CameraSimParams& p) {
         p.blooming = true, p.vignetting = 1, p.codec = sim::VideoCodec::kMjpg, p.mjpg_quality = 90;
       }},
  };
  for (const auto& [name, edit, tracker_edit] : rows) {
    Score sum;
    double se = 0, sh = 0, bp = 0, bh = 0, tp = 0, th = 0;
    for (uint64_t seed : {1, 2, 3}) {
      sim::ScenarioConfig c = issue16Scenario(seed);
      edit(c.camera);
      sim::ScenarioConfig uncompressed = c;
      uncompressed.camera.codec = sim::VideoCodec::kFfv1;
      const sim::SimResult r = sim::simulate(c);
      test::TempDir dir;
      const Score s = trackRecording(c, r, dir.path(), &uncompressed, tracker_edit);
      const double n = static_cast<double>(s.posed), nb = static_cast<double>(s.bounded);
      se += n * s.ate_rms_m * s.ate_rms_m, sh += n * s.heading_rms_rad * s.heading_rms_rad;
      bp += nb * s.crb_position_m * s.crb_position_m, bh += nb * s.crb_heading_rad * s.crb_heading_rad;
      tp += nb * s.tracker_crb_position_m * s.tracker_crb_position_m;
      th += nb * s.tracker_crb_heading_rad * s.tracker_crb_heading_rad;
      sum.frames += s.frames, sum.posed += s.posed, sum.bounded += s.bounded;
    }
    const double n = static_cast<double>(sum.posed), nb = static_cast<double>(sum.bounded);
    sum.ate_rms_m = std::sqrt(se / n), sum.heading_rms_rad = std::sqrt(sh / n);
    sum.crb_position_m = std::sqrt(bp / nb), sum.crb_heading_rad = std::sqrt(bh / nb);
    sum.tracker_crb_position_m = std::sqrt(tp / nb), sum.tracker_crb_heading_rad = std::sqrt(th / nb);
    fmt::print("| {} | {} |\n", name, describe(sum));
    std::fflush(stdout);
  }
}

}  // namespace
}  // namespace omniloc
