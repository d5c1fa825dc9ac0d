// `omniloc replay` end to end: a simulated recording with video and truth, and the real
// OptiOdom data (no video).
#include <omniloc/data/calibration.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/replay/replay.h>
#include <omniloc/replay/report.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "support/optiodom_runs.h"
#include "support/temp_dir.h"

namespace omniloc {
namespace {

namespace fs = std::filesystem;

using test::slurp;

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(OMNILOC_BINARY) + " " + args + " > " + log.string() + " 2>&1";
  return std::system(cmd.c_str());
}

// The simulator's 48 s `calibration` recording (video, four slip events, one per wheel), replayed
// once with automatic calibration; the checks below share it (one test: simulation and replay
// run once).
struct SimRun {
  test::TempDir* dir_;
  fs::path sim() const { return dir_->path() / "sim"; }
  fs::path out() const { return dir_->path() / "out"; }
};

void checkCalibratesByItselfAndSaysSo(const SimRun& R) {
  const std::string log = slurp(R.dir_->path() / "replay.log");
  EXPECT_NE(log.find("no --calib given and the recording has a video: calibrating"), std::string::npos) << log;
  for (const char* f : {"camera.tum", "odometry.tum", "fused.tum", "slip.csv", "calib.yaml", "metrics.json",
                        "report.html", "odometry_cov.csv", "glitches.csv", "camera_kitti.txt", "fused_euroc.csv",
                        "odometry_times.txt"})
    EXPECT_TRUE(fs::exists(R.out() / f)) << f;
  for (const fs::directory_entry& e : fs::directory_iterator(R.out())) EXPECT_NE(e.path().extension(), ".tmp") << e.path();
  // The estimated offset against the simulator's truth.
  const data::Calibration c = data::readCalibration(R.out() / "calib.yaml");
  ASSERT_TRUE(c.camera_time_offset_s.has_value());
  const nlohmann::json truth = nlohmann::json::parse(slurp(R.sim() / "truth.json"));
  const double true_offset = truth["camera_time_offset_s"].get<double>();
  ::testing::Test::RecordProperty("offset_error_ms", std::to_string(1e3 * (*c.camera_time_offset_s - true_offset)));
  // Measured (seed 1): offset 0.12 ms off, radii 0.004-0.025 % (3.7-24 um), half base 44 um; bounds ~30 % above.
  EXPECT_NEAR(*c.camera_time_offset_s, true_offset, 0.16e-3);
  for (size_t i = 0; i < 4; ++i)
    EXPECT_NEAR(c.wheel_radii_m[i], truth["wheel_radii_m"][i].get<double>(), 32e-6) << "wheel " << i + 1;
  EXPECT_NEAR(c.half_base_m, truth["half_base_m"].get<double>(), 58e-6);
}

void checkCameraTrackIsOnTheEncoderClock(const SimRun& R) {
  // camera.tum = frames.csv times + the offset in calib.yaml (frames without a pose are skipped).
  const data::Calibration c = data::readCalibration(R.out() / "calib.yaml");
  const data::Trajectory cam = data::readTum(R.out() / "camera.tum");
  const data::FrameLog frames = data::readFrames(R.sim() / "frames.csv");
  ASSERT_GT(cam.size(), frames.size() * 9 / 10);
  size_t j = 0;
  for (size_t k = 0; k < cam.size(); ++k) {
    while (j < frames.size() && frames.t_camera_s[j] + *c.camera_time_offset_s < cam.t_s[k] - 1e-5) ++j;
    ASSERT_LT(j, frames.size());
    EXPECT_NEAR(cam.t_s[k], frames.t_camera_s[j] + *c.camera_time_offset_s, 2e-6);
  }
  // And it agrees with the ground truth on that clock (sub-millimetre).
  const data::EvaluationResult e = data::evaluate(data::readTum(R.sim() / "groundtruth.tum"), cam,
                                                  {data::Alignment::kNone, 0.02, 1.0});
  EXPECT_LT(e.ate_m.rmse, 0.15e-3);  // 0.140 mm measured, as in metrics.json
}

// The replay decoded with one decoder per core (FFV1: chunks in parallel); one decoder from the
// start of the file gives byte-identical poses (vision/video_reader.h).
void checkParallelDecodingGivesTheSequentialPoses(const SimRun& R) {
  const std::string log = slurp(R.dir_->path() / "replay.log");
  if (std::thread::hardware_concurrency() > 1) {
    EXPECT_NE(log.find(" decoders, chunks of"), std::string::npos) << log;  // one per core
  }
  const fs::path seq = R.dir_->path() / "sequential.tum";
  ASSERT_EQ(run(fmt::format("track {} --calib {} --decoders 1 --out {}", R.sim().string(),
                            (R.out() / "calib.yaml").string(), seq.string()),
                R.dir_->path() / "track.log"),
            0)
      << slurp(R.dir_->path() / "track.log");
  EXPECT_NE(slurp(R.dir_->path() / "track.log").find("1 decoder (FFV1; asked for)"), std::string::npos);
  EXPECT_EQ(slurp(seq), slurp(R.out() / "camera.tum"));
}

void checkMetricsEqualOmnilocEvaluate(const SimRun& R) {
  const nlohmann::json m = nlohmann::json::parse(slurp(R.out() / "metrics.json"));
  ASSERT_EQ(m["trajectories"].size(), 3u);
  for (const char* name : {"camera", "odometry", "fused"})
    for (const char* align : {"none", "se2"}) {
      const fs::path json = R.dir_->path() / fmt::format("eval_{}_{}.json", name, align);
      ASSERT_EQ(run(fmt::format("evaluate {} {} --align {} --json {}", (R.sim() / "groundtruth.tum").string(),
                                (R.out() / (std::string(name) + ".tum")).string(), align, json.string()),
                    R.dir_->path() / "eval.log"),
                0);
      const nlohmann::json e = nlohmann::json::parse(slurp(json));
      const nlohmann::json& r = m["trajectories"][name][align];
      EXPECT_EQ(r["matched"], e["matched"]) << name << " " << align;
      for (const char* stat : {"ate_m", "heading_error_deg", "rpe_translation_m", "rpe_rotation_deg"})
        for (const char* f : {"rmse", "max", "mean", "median"})
          EXPECT_DOUBLE_EQ(r[stat][f].get<double>(), e[stat][f].get<double>()) << name << " " << align << " " << stat;
    }
  // The figures themselves: checkCameraAndFusedAccuracyOnTheEncoderClock.
}

void checkReportIsSelfContainedWithPlotsAndFrame(const SimRun& R) {
  const std::string html = slurp(R.out() / "report.html");
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  size_t svgs = 0;
  for (size_t p = html.find("data:image/svg+xml;base64,"); p != std::string::npos;
       p = html.find("data:image/svg+xml;base64,", p + 1))
    ++svgs;
  EXPECT_EQ(svgs, 3u);  // trajectories, errors, slip residual
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(html.find("camera time offset [s]"), std::string::npos);
  EXPECT_NE(html.find("wheel 4 radius [m]"), std::string::npos);
  EXPECT_EQ(html.find("Plots not drawn"), std::string::npos);
}

void checkEverySlipEventFoundWithTheRightWheel(const SimRun& R) {
  const nlohmann::json truth = nlohmann::json::parse(slurp(R.sim() / "truth.json"));
  std::ifstream in(R.out() / "slip.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_start,t_end,wheel,peak,confidence");
  struct Row {
    double t0, t1;
    int wheel;
    double peak, confidence;
  };
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    Row r{};
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%d,%lf,%lf", &r.t0, &r.t1, &r.wheel, &r.peak, &r.confidence), 5) << line;
    EXPECT_GE(r.confidence, 0.25);
    EXPECT_LE(r.confidence, 1.0);
    rows.push_back(r);
  }
  ASSERT_EQ(truth["slip_intervals"].size(), 4u);
  for (const nlohmann::json& t : truth["slip_intervals"]) {
    const double t0 = t[0].get<double>(), t1 = t[1].get<double>();
    const int wheel = t[2].get<int>();
    bool found = false;
    for (const Row& r : rows)
      if (r.t0 <= t1 + 0.1 && r.t1 >= t0 - 0.1) {
        found = true;
        EXPECT_EQ(r.wheel, wheel) << "slip at " << t0 << " s";
        EXPECT_NEAR(r.t0, t0, 0.007);  // measured at most 4.9 ms early
      }
    EXPECT_TRUE(found) << "slip of wheel " << wheel << " at " << t0 << " s not detected";
  }
  EXPECT_EQ(rows.size(), 4u);  // no false interval
}

void checkCameraAndFusedAccuracyOnTheEncoderClock(const SimRun& R) {
  const nlohmann::json m = nlohmann::json::parse(slurp(R.out() / "metrics.json"));
  const double cam = m["trajectories"]["camera"]["none"]["ate_m"]["rmse"].get<double>();
  const double fused = m["trajectories"]["fused"]["none"]["ate_m"]["rmse"].get<double>();
  ::testing::Test::RecordProperty("camera_ate_mm", std::to_string(1e3 * cam));
  ::testing::Test::RecordProperty("fused_ate_mm", std::to_string(1e3 * fused));
  const double odo = m["trajectories"]["odometry"]["none"]["ate_m"]["rmse"].get<double>();
  ::testing::Test::RecordProperty("odometry_ate_mm", std::to_string(1e3 * odo));
  std::cout << fmt::format("camera ATE {:.4f} mm, fused {:.4f} mm, odometry {:.4f} mm (align none)\n", 1e3 * cam,
                           1e3 * fused, 1e3 * odo);
  // Measured (seed 1, README): camera 0.140, fused 0.0220, odometry 0.1977 mm; bounds 7-35 % above.
  EXPECT_LE(cam, 0.15e-3);
  EXPECT_LE(fused, 0.028e-3);
  EXPECT_LE(odo, 0.25e-3);
  EXPECT_GT(odo, 4 * fused);
}

// SIGINT to a replay child mid-tracking: exit 130, a message, and complete files that parse.
void checkSigintLeavesValidFiles(const SimRun& R) {
  const fs::path o = R.dir_->path() / "interrupted", log = R.dir_->path() / "interrupted.log";
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(fd, 1), dup2(fd, 2);
    execl(OMNILOC_BINARY, OMNILOC_BINARY, "replay", R.sim().c_str(), "--out", o.c_str(), "--robust", "--quiet",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Wait until tracking has started (the log says so), then a little into it.
  for (int i = 0; i < 600 && slurp(log).find("tracking") == std::string::npos; ++i) usleep(50000);
  usleep(1500000);
  ASSERT_EQ(kill(pid, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  const std::string text = slurp(log);
  ASSERT_TRUE(WIFEXITED(status)) << text;
  EXPECT_EQ(WEXITSTATUS(status), 130) << text;
  EXPECT_NE(text.find("omniloc: interrupted: the files in"), std::string::npos) << text;
  for (const char* f : {"camera.tum", "odometry.tum", "fused.tum"}) {
    const data::Trajectory t = data::readTum(o / f);  // throws on a partial line
    EXPECT_GT(t.size(), 10u) << f;
    EXPECT_LT(t.t_s.back(), 47.0) << f;  // only what was processed
  }
  const nlohmann::json m = nlohmann::json::parse(slurp(o / "metrics.json"));
  EXPECT_EQ(m["trajectories"].size(), 3u);
  EXPECT_NE(slurp(o / "report.html").find("INTERRUPTED while tracking"), std::string::npos);
  for (const fs::directory_entry& e : fs::directory_iterator(o)) EXPECT_NE(e.path().extension(), ".tmp") << e.path();
}

TEST(ReplaySim, CalibrationScenarioEndToEnd) {
  test::TempDir dir;
  const SimRun R{&dir};
  ASSERT_EQ(run("sim --scenario calibration --seed 1 --out " + R.sim().string(), dir.path() / "sim.log"), 0)
      << slurp(dir.path() / "sim.log");
  ASSERT_EQ(run("replay " + R.sim().string() + " --robust --out " + R.out().string(), dir.path() / "replay.log"), 0)
      << slurp(dir.path() / "replay.log");
  {
    SCOPED_TRACE("CalibratesByItselfAndSaysSo");
    checkCalibratesByItselfAndSaysSo(R);
  }
  {
    SCOPED_TRACE("CameraTrackIsOnTheEncoderClock");
    checkCameraTrackIsOnTheEncoderClock(R);
  }
  {
    SCOPED_TRACE("ParallelDecodingGivesTheSequentialPoses");
    checkParallelDecodingGivesTheSequentialPoses(R);
  }
  {
    SCOPED_TRACE("MetricsEqualOmnilocEvaluate");
    checkMetricsEqualOmnilocEvaluate(R);
  }
  {
    SCOPED_TRACE("ReportIsSelfContainedWithPlotsAndFrame");
    checkReportIsSelfContainedWithPlotsAndFrame(R);
  }
  {
    SCOPED_TRACE("EverySlipEventFoundWithTheRightWheel");
    checkEverySlipEventFoundWithTheRightWheel(R);
  }
  {
    SCOPED_TRACE("CameraAndFusedAccuracyOnTheEncoderClock");
    checkCameraAndFusedAccuracyOnTheEncoderClock(R);
  }
  {
    SCOPED_TRACE("SigintLeavesValidFiles");
    checkSigintLeavesValidFiles(R);
  }
}

TEST(Replay, RealDataWithoutVideoWritesOdometrySlipAndReport) {
  test::TempDir dir;
  const std::vector<fs::path> runs = test::importOptiOdomRuns(dir.path() / "runs");
  const fs::path o = dir.path() / "out";
  ASSERT_EQ(run("replay " + runs[0].string() + " --robust --out " + o.string(), dir.path() / "log"), 0)
      << slurp(dir.path() / "log");
  for (const char* f : {"odometry.tum", "slip.csv", "report.html", "metrics.json"}) EXPECT_TRUE(fs::exists(o / f)) << f;
  for (const char* f : {"camera.tum", "fused.tum", "calib.yaml"}) EXPECT_FALSE(fs::exists(o / f)) << f;
  const std::string slip = slurp(o / "slip.csv");
  EXPECT_EQ(slip.substr(0, slip.find('\n')), "t_start,t_end,wheel,peak,confidence");
  const size_t lines = static_cast<size_t>(std::count(slip.begin(), slip.end(), '\n'));
  EXPECT_GT(lines, 1u);  // run 1 slips (17 intervals, README)
  const std::string html = slurp(o / "report.html");
  EXPECT_NE(html.find("no video"), std::string::npos);
  EXPECT_EQ(html.find("Plots not drawn"), std::string::npos);
  // Without gnuplot the report is still written and says why it has no plots.
  const fs::path o2 = dir.path() / "nognuplot";
  ASSERT_EQ(setenv("OMNILOC_GNUPLOT", "/nonexistent/gnuplot", 1), 0);
  const int rc = run("replay " + runs[0].string() + " --out " + o2.string(), dir.path() / "nognuplot.log");
  unsetenv("OMNILOC_GNUPLOT");
  ASSERT_EQ(rc, 0) << slurp(dir.path() / "nognuplot.log");
  const std::string html2 = slurp(o2 / "report.html");
  EXPECT_NE(html2.find("Plots not drawn: '/nonexistent/gnuplot' failed"), std::string::npos);
  EXPECT_EQ(html2.find("data:image/svg+xml"), std::string::npos);
  EXPECT_NE(html2.find("<table>"), std::string::npos);
  const nlohmann::json m = nlohmann::json::parse(slurp(o / "metrics.json"));
  // The same odometry scored by the library: max position error within the README's nominal run-1 figure class.
  const double max_err = m["trajectories"]["odometry"]["none"]["ate_m"]["max"].get<double>();
  EXPECT_GT(max_err, 0.1);
  EXPECT_LT(max_err, 0.25);
}

// A video in which no frame gives a pose (all three LEDs occluded throughout): the outputs that can
// be written are, the failure is in metrics.json and the report, and the exit is 3 unless
// --allow-fallback.
TEST(ReplayFailures, VideoWithoutAnyPoseExitsNonZeroUnlessAllowed) {
  test::TempDir dir;
  const fs::path sim = dir.path() / "sim", cfg = dir.path() / "occluded.cfg";
  std::ofstream(cfg) << "occlusion: 0, 100, 1\nocclusion: 0, 100, 2\nocclusion: 0, 100, 3\n";
  ASSERT_EQ(run(fmt::format("sim --scenario spin --duration 3 --config {} --out {}", cfg.string(), sim.string()),
                dir.path() / "sim.log"),
            0)
      << slurp(dir.path() / "sim.log");
  const fs::path o = dir.path() / "out", log = dir.path() / "replay.log";
  EXPECT_EQ(WEXITSTATUS(run(fmt::format("replay {} --out {} --quiet", sim.string(), o.string()), log)), 3) << slurp(log);
  const std::string text = slurp(log);
  EXPECT_NE(text.find("video.mkv: no pose from any of 87 frames"), std::string::npos) << text;
  EXPECT_NE(text.find("--allow-fallback accepts them"), std::string::npos) << text;
  const nlohmann::json m = nlohmann::json::parse(slurp(o / "metrics.json"));
  ASSERT_EQ(m["failures"].size(), 1u) << m.dump(2);  // the empty camera.tum is not scored: no second failure
  EXPECT_EQ(m["frames"]["processed"], 87);
  EXPECT_EQ(m["frames"]["posed"], 0);
  EXPECT_EQ(m["calibration"]["source"], "nominal");
  EXPECT_EQ(m["trajectories"].size(), 1u);  // odometry only
  EXPECT_NE(slurp(o / "report.html").find("class=\"fail\""), std::string::npos);
  const fs::path o2 = dir.path() / "allowed";
  EXPECT_EQ(run(fmt::format("replay {} --out {} --quiet --allow-fallback", sim.string(), o2.string()), log), 0)
      << slurp(log);
  EXPECT_TRUE(nlohmann::json::parse(slurp(o2 / "metrics.json"))["failures_allowed"].get<bool>());
}

// Ground truth that cannot score the odometry (one pose): an error naming groundtruth.tum. And
// without ground truth metrics.json is still written, with the run's summary and no scores.
TEST(ReplayFailures, UnscorableGroundTruthNamedAndMetricsAlwaysWritten) {
  test::TempDir dir;
  const std::vector<fs::path> runs = test::importOptiOdomRuns(dir.path() / "runs");
  const fs::path one = dir.path() / "one-pose", none = dir.path() / "no-gt";
  fs::copy(runs[0], one, fs::copy_options::recursive);
  fs::copy(runs[0], none, fs::copy_options::recursive);
  fs::remove(none / "groundtruth.tum");
  {
    std::ifstream in(runs[0] / "groundtruth.tum");
    std::ofstream out(one / "groundtruth.tum");
    std::string line;
    while (std::getline(in, line)) {
      out << line << "\n";
      if (!line.empty() && line[0] != '#') break;
    }
  }
  const fs::path log = dir.path() / "log";
  EXPECT_EQ(WEXITSTATUS(run(fmt::format("replay {} --out {} --quiet", one.string(), (dir.path() / "o1").string()), log)), 3)
      << slurp(log);
  const nlohmann::json m1 = nlohmann::json::parse(slurp(dir.path() / "o1" / "metrics.json"));
  ASSERT_EQ(m1["failures"].size(), 1u) << m1.dump(2);
  EXPECT_NE(m1["failures"][0].get<std::string>().find((one / "groundtruth.tum").string()), std::string::npos);
  EXPECT_NE(m1["failures"][0].get<std::string>().find("odometry.tum not scored"), std::string::npos);

  ASSERT_EQ(run(fmt::format("replay {} --out {} --quiet", none.string(), (dir.path() / "o2").string()), log), 0)
      << slurp(log);
  const nlohmann::json m2 = nlohmann::json::parse(slurp(dir.path() / "o2" / "metrics.json"));
  EXPECT_TRUE(m2["reference"].is_null());
  EXPECT_TRUE(m2["trajectories"].empty());
  EXPECT_TRUE(m2["failures"].empty());
  EXPECT_TRUE(m2["frames"].is_null());  // no video
  const std::string slip = slurp(dir.path() / "o2" / "slip.csv");
  EXPECT_EQ(m2["slips"]["intervals"].get<size_t>(), static_cast<size_t>(std::count(slip.begin(), slip.end(), '\n')) - 1);
  EXPECT_GT(m2["encoders"]["duration_s"].get<double>(), 50.0);
  EXPECT_GT(m2["times_s"]["wall"].get<double>(), 0.0);
}

TEST(Exports, KittiAndEurocRowsReproduceThePoses) {
  test::TempDir dir;
  data::Trajectory t;
  t.push_back(1.5, {0.25, -0.5, 0.3});
  t.push_back(1.505, {0.3, -0.45, -2.9});
  replay::writeKitti(t, dir.path() / "k.txt", dir.path() / "t.txt");
  replay::writeEurocCsv(t, dir.path() / "e.csv");
  std::ifstream k(dir.path() / "k.txt"), tt(dir.path() / "t.txt"), e(dir.path() / "e.csv");
  std::string header;
  std::getline(e, header);
  EXPECT_EQ(header, "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []");
  for (size_t i = 0; i < t.size(); ++i) {
    double m[12], time;
    for (double& v : m) ASSERT_TRUE(k >> v);
    ASSERT_TRUE(tt >> time);
    const mrpt::math::TPose2D& p = t.T_world_body[i];
    EXPECT_NEAR(time, t.t_s[i], 1e-9);
    EXPECT_NEAR(m[3], p.x, 1e-9);
    EXPECT_NEAR(m[7], p.y, 1e-9);
    EXPECT_NEAR(std::atan2(m[4], m[0]), p.phi, 1e-8);
    EXPECT_NEAR(m[1], -m[4], 1e-9);  // rotation about z
    EXPECT_EQ(m[10], 1.0);
    std::string line;
    ASSERT_TRUE(std::getline(e, line));
    long long ns;
    double x, y, z, qw, qx, qy, qz;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lld,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &ns, &x, &y, &z, &qw, &qx, &qy, &qz), 8);
    EXPECT_EQ(ns, std::llround(t.t_s[i] * 1e9));
    EXPECT_NEAR(x, p.x, 1e-9);
    EXPECT_NEAR(2 * std::atan2(qz, qw), p.phi, 1e-8);
  }
}

TEST(Report, Base64MatchesRfc4648Vectors) {
  EXPECT_EQ(replay::base64(""), "");
  EXPECT_EQ(replay::base64("f"), "Zg==");
  EXPECT_EQ(replay::base64("fo"), "Zm8=");
  EXPECT_EQ(replay::base64("foo"), "Zm9v");
  EXPECT_EQ(replay::base64("foob"), "Zm9vYg==");
  EXPECT_EQ(replay::base64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(replay::base64("foobar"), "Zm9vYmFy");
}

}  // namespace
}  // namespace omniloc
