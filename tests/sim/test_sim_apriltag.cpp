// Issue 16: a simulated recording with the AprilTag (sim --config `apriltag: 0.24, 0`), tracked
// by `omniloc track` and replayed by `omniloc replay`, against the simulator's truth; the LED
// recording of the same scenario and seed tracked beside it.
#include <omniloc/data/frames.h>
#include <omniloc/data/metrics.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"

namespace omniloc {
namespace {

namespace fs = std::filesystem;

int run(const std::string& args) {
  return std::system((std::string(OMNILOC_BINARY) + " " + args + " > /dev/null 2>&1").c_str());
}

// ATE and heading rms of `estimate` against the reference interpolated at each pose's time
// (`omniloc evaluate --align none --association interpolate`).
data::EvaluationResult score(const fs::path& reference, const fs::path& estimate) {
  data::EvaluateOptions o;
  o.alignment = data::Alignment::kNone;
  o.association = data::Association::kInterpolate;
  return data::evaluateFiles(reference, estimate, o);
}

TEST(SimAprilTag, TrackAndReplayFollowTruth) {
  test::TempDir dir;
  const fs::path tag = dir.path() / "tag", leds = dir.path() / "leds";
  const fs::path cfg = dir.write("tag.cfg", "apriltag: 0.24, 0  # edge [m], tag36h11 id\n");
  ASSERT_EQ(run("sim --scenario square --seed 1 --duration 9 --config " + cfg.string() + " --out " + tag.string()), 0);
  ASSERT_EQ(run("sim --scenario square --seed 1 --duration 9 --out " + leds.string()), 0);
  const data::Platform platform = data::readPlatform(tag / "platform.yaml");
  ASSERT_EQ(platform.marker, data::MarkerKind::kAprilTag);
  ASSERT_TRUE(platform.apriltag);
  EXPECT_EQ(platform.apriltag->size_m, 0.24);

  for (const fs::path& d : {tag, leds})
    ASSERT_EQ(run("track " + d.string() + " --out " + (d / "track.tum").string() + " --time-offset 0.0375"), 0) << d;
  const data::EvaluationResult t = score(tag / "groundtruth.tum", tag / "track.tum");
  const data::EvaluationResult l = score(leds / "groundtruth.tum", leds / "track.tum");
  std::printf("[sim-apriltag] track: tag %zu of %zu poses, ATE rms %.4f mm, heading rms %.4f deg; "
              "LEDs %zu poses, ATE rms %.4f mm, heading rms %.4f deg\n",
              t.matched, t.estimate_poses, 1e3 * t.ate_m.rmse, t.heading_deg.rmse, l.matched, 1e3 * l.ate_m.rmse,
              l.heading_deg.rmse);
  // Measured (seed 1, 9 s): every one of the 265 delivered frames posed by either marker; tag
  // 0.0857 mm, 0.0293 deg; LEDs 0.0457 mm, 0.0104 deg.
  EXPECT_EQ(t.matched, data::readFrames(tag / "frames.csv").size());
  EXPECT_LT(t.ate_m.rmse, 0.103e-3);
  EXPECT_LT(t.heading_deg.rmse, 0.035);
  EXPECT_LT(l.ate_m.rmse, 0.055e-3);
  EXPECT_LT(l.heading_deg.rmse, 0.0125);

  // Replay with the nominal parameters and the true clock offset (a 9 s square does not fix the
  // offset by itself: the calibration finds 28.4 +- 6.5 ms for the tag, 28.6 +- 7.9 ms for the LEDs).
  const fs::path calib = dir.write("calib.yaml", "%YAML:1.0\n---\nwheel_radii: [0.1, 0.1, 0.1, 0.1]\nhalf_base: 0.25\n"
                                                 "camera_time_offset: 0.0375\n");
  ASSERT_EQ(run("replay " + tag.string() + " --out " + (dir.path() / "replay").string() + " --calib " + calib.string() +
                " --quiet --no-report --no-exports"),
            0);
  std::ifstream metrics_file(dir.path() / "replay" / "metrics.json");
  const nlohmann::json metrics = nlohmann::json::parse(metrics_file);
  EXPECT_EQ(metrics["frames"]["apriltag"], t.matched) << metrics["frames"].dump();
  EXPECT_EQ(metrics["frames"]["three_leds"], 0);
  const data::EvaluationResult rc = score(tag / "groundtruth.tum", dir.path() / "replay" / "camera.tum");
  const data::EvaluationResult rf = score(tag / "groundtruth.tum", dir.path() / "replay" / "fused.tum");
  std::printf("[sim-apriltag] replay: camera %zu poses, ATE rms %.4f mm, heading rms %.4f deg; fused ATE rms %.4f mm, "
              "heading rms %.4f deg\n",
              rc.matched, 1e3 * rc.ate_m.rmse, rc.heading_deg.rmse, 1e3 * rf.ate_m.rmse, rf.heading_deg.rmse);
  // Replay's camera track is track's (one tracking loop); fused with the nominal wheel model
  // measured 0.990 mm (the simulated wheels differ from nominal).
  EXPECT_EQ(rc.matched, t.matched);
  EXPECT_NEAR(rc.ate_m.rmse, t.ate_m.rmse, 1e-9);
  EXPECT_LT(rf.ate_m.rmse, 1.2e-3);
}

}  // namespace
}  // namespace omniloc
