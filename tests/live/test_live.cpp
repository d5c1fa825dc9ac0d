// omniloc live: the encoder line protocol, sources and their errors, and the app end to end
// (headless poses == omniloc track on the recording; record -> replay; Ctrl-C; bad sources).
#include <omniloc/data/error.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/live/sources.h>
#include <omniloc/sim/simulator.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/videoio.hpp>

#include "support/temp_dir.h"
#include "support/trajectory_rms.h"
#include "support/udp_port.h"

namespace omniloc {
namespace {

using test::slurp;

// Runs the omniloc binary with `args`; stdout and stderr into dir/NAME.out and .err.
int omniloc(const test::TempDir& dir, const std::string& name, const std::string& args) {
  const std::string cmd = std::string(OMNILOC_BINARY) + " " + args + " > " + (dir.path() / (name + ".out")).string() +
                          " 2> " + (dir.path() / (name + ".err")).string();
  const int status = std::system(cmd.c_str());
  std::cout << "$ omniloc " << args << "\n" << slurp(dir.path() / (name + ".err"));
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(EncoderLineParser, ParsesSamplesAndIgnoresHeaderCommentsBlank) {
  live::EncoderLineParser p("udp:5005", 4);
  EXPECT_FALSE(p.parse("t,enc1,enc2,enc3,enc4"));
  EXPECT_FALSE(p.parse("# comment"));
  EXPECT_FALSE(p.parse(""));
  const auto s = p.parse("1.250000,10,-3,65535,0\r");
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->t_encoder_s, 1.25);
  EXPECT_EQ(s->ticks, (std::vector<int64_t>{10, -3, 65535, 0}));
  EXPECT_EQ(p.malformed(), 0u);
}

TEST(EncoderLineParser, SkipsAndCountsMalformedLinesThenAbortsAfterTooManyInARow) {
  live::EncoderLineParser p("enc.csv", 4, 3);
  ASSERT_TRUE(p.parse("1.0,0,0,0,0"));
  EXPECT_FALSE(p.parse("1.1,0,0,12a4,0"));  // line 2: reported, skipped
  EXPECT_EQ(p.malformed(), 1u);
  ASSERT_TRUE(p.parse("1.2,1,1,1,1"));      // a good line resets the run
  EXPECT_FALSE(p.parse("1.2,1,1,1,1"));     // t does not increase
  EXPECT_FALSE(p.parse("1.3,1,1,1"));       // 4 fields
  test::expectError<data::InputError>([&] { p.parse("nan,1,1,1,1"); },
                                      "enc.csv:6: t: not a finite number: \"nan\" (3 malformed lines in a row: not "
                                      "the t,enc1,...,enc4 protocol)");
  EXPECT_EQ(p.malformed(), 4u);
}

TEST(EncoderLineParser, NamesTheBadField) {
  live::EncoderLineParser p("s", 4, 1);
  test::expectError<data::InputError>([&] { p.parse("1.0,1,2,12a4,4"); },
                                      "s:1: enc3: not an integer: \"12a4\" (1 malformed lines in a row: not the "
                                      "t,enc1,...,enc4 protocol)");
  live::EncoderLineParser q("s", 4, 1);
  test::expectError<data::InputError>([&] { q.parse("1.0,1,2,3,4,5"); },
                                      "s:1: 6 fields, expected 5 (t and 4 counters) (1 malformed lines in a row: not "
                                      "the t,enc1,...,enc4 protocol)");
}

TEST(EncoderSources, UdpPortInUseIsOneClearError) {
  int fd = -1;
  const int port = test::boundUdpPort(fd);
  test::expectError<data::InputError>(
      [&] { live::openEncoderSource("udp:" + std::to_string(port), 4, 10, nullptr); },
      "--encoders: udp:" + std::to_string(port) + ": cannot listen on UDP port " + std::to_string(port) +
          ": Address already in use");
  ::close(fd);
}

TEST(EncoderSources, UdpReceivesDatagramsOfWholeLines) {
  int fd = -1;
  const int port = test::boundUdpPort(fd);
  ::close(fd);  // free again (a race with other processes is possible but unlikely)
  auto src = live::openEncoderSource("udp:" + std::to_string(port), 4, 10, nullptr);
  const int tx = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  for (const std::string msg : {"0.0,1,2,3,4\n", "0.005,2,3,4,5\n0.010,3,4,5,6\n", "0.015,4,5,x,7", "0.020,5,6,7,8"})
    ::sendto(tx, msg.data(), msg.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::close(tx);
  std::vector<live::EncoderSample> got;
  for (int i = 0; i < 100 && got.size() < 4; ++i) {
    src->poll(got);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(got.size(), 4u);
  EXPECT_DOUBLE_EQ(got[3].t_encoder_s, 0.020);
  EXPECT_EQ(got[3].ticks[3], 8);
  EXPECT_EQ(src->malformed(), 1u);
}

TEST(EncoderSources, SerialPortFromAPseudoTerminal) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const std::string slave = ::ptsname(master);
  auto src = live::openEncoderSource("serial:" + slave + ":115200", 4, 10, nullptr);
  // The bytes before the first newline may be half a line: dropped by the sync rule.
  const std::string bytes = "3,4\n1.0,1,2,3,4\n1.1,2,3,4,5\n";
  ASSERT_EQ(::write(master, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  std::vector<live::EncoderSample> got;
  for (int i = 0; i < 100 && got.size() < 2; ++i) {
    src->poll(got);
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_EQ(got.size(), 2u);
  EXPECT_DOUBLE_EQ(got[1].t_encoder_s, 1.1);
  EXPECT_EQ(src->malformed(), 0u);
  ::close(master);
}

TEST(EncoderSources, BadSpecsAndMissingDevices) {
  test::expectError<data::InputError>([] { live::openEncoderSource("serial:/dev/ttyNOPE0", 4, 10, nullptr); },
                                      "/dev/ttyNOPE0: --encoders: cannot open serial port: No such file or directory");
  test::expectError<data::InputError>([] { live::openEncoderSource("serial:/dev/null:1234", 4, 10, nullptr); },
                                      "--encoders: serial:/dev/null:1234: baud \"1234\" not one of 9600 19200 38400 "
                                      "57600 115200 230400 460800 921600");
  test::expectError<data::InputError>([] { live::openEncoderSource("serial:/dev/null", 4, 10, nullptr); },
                                      "/dev/null: --encoders: not a serial port: Inappropriate ioctl for device");
  test::expectError<data::InputError>([] { live::openEncoderSource("udp:70000", 4, 10, nullptr); },
                                      "--encoders: udp:70000: port must be an integer in 1..65535");
  test::expectError<data::InputError>([] { live::openEncoderSource("tcp:1", 4, 10, nullptr); },
                                      "--encoders: tcp:1: expected serial:DEVICE[:BAUD], udp:PORT, file:PATH or sim");
  test::expectError<data::InputError>([] { live::openEncoderSource("sim", 4, 10, nullptr); },
                                      "--encoders: sim: needs --camera sim:SCENARIO (the same simulation)");
  test::expectError<data::InputError>([] { live::openCameraSource("/dev/video99", nullptr, 1); },
                                      "/dev/video99: --camera: no such device");
  test::expectError<data::InputError>([] { live::openCameraSource("/nonexistent/run.mkv", nullptr, 1); },
                                      "/nonexistent/run.mkv: --camera: no such file");
}

// Headless poses of a simulated run equal `omniloc track` on its recording (the acceptance
// test), and the recording replays.
TEST(LiveApp, HeadlessPosesEqualTrackOnTheRecordingAndItReplays) {
  test::TempDir dir;
  const auto rec = dir.path() / "rec";
  ASSERT_EQ(omniloc(dir, "live", "live --camera sim:square --encoders sim --headless --speed 0 --duration 4 --record " +
                                     rec.string()),
            0);
  const double offset = sim::makeScenario("square", 1).camera.time_offset_s;
  ASSERT_EQ(omniloc(dir, "track", "track " + rec.string() + " --time-offset " + std::to_string(offset) + " --out " +
                                      (dir.path() / "track.tum").string()),
            0);
  const data::Trajectory live = data::readTum(dir.path() / "live.out");
  const data::Trajectory track = data::readTum(dir.path() / "track.tum");
  ASSERT_GT(live.size(), 100u);  // 4 s at 30 fps, less the simulator's dropped frames
  ASSERT_EQ(live.size(), track.size());
  double worst_m = 0, worst_dt = 0;
  for (size_t k = 0; k < live.size(); ++k) {
    worst_m = std::max(worst_m, std::hypot(live.T_world_body[k].x - track.T_world_body[k].x,
                                           live.T_world_body[k].y - track.T_world_body[k].y));
    worst_dt = std::max(worst_dt, std::abs(live.t_s[k] - track.t_s[k]));
  }
  std::cout << "live vs track: " << live.size() << " poses, max difference " << worst_m * 1e3 << " mm, " << worst_dt
            << " s\n";
  RecordProperty("max_pose_difference_m", std::to_string(worst_m));
  EXPECT_EQ(worst_m, 0.0);  // bit-identical as parsed from the two files (README)
  EXPECT_EQ(worst_dt, 0.0);
  // The recording is a dataset replay reads unchanged.
  ASSERT_EQ(omniloc(dir, "replay", "replay " + rec.string() + " --out " + (dir.path() / "replay").string()), 0);
  EXPECT_GT(data::readTum(dir.path() / "replay/odometry.tum").size(), 700u);  // 200 Hz x 4 s
}

// The fused estimate follows the camera (simulated square, uncalibrated radii): every frame
// accepted, within a few mm of the camera pose at the same instant.
TEST(LiveApp, FusedEstimateTracksTheCamera) {
  test::TempDir dir;
  ASSERT_EQ(omniloc(dir, "cam", "live --camera sim:square --encoders sim --headless --speed 0 --duration 6"), 0);
  ASSERT_EQ(omniloc(dir, "fused", "live --camera sim:square --encoders sim --headless --speed 0 --duration 6 --print fused"), 0);
  const data::Trajectory cam = data::readTum(dir.path() / "cam.out"), fused = data::readTum(dir.path() / "fused.out");
  ASSERT_GT(fused.size(), 150u);
  const auto [rms, n] = test::positionRms(cam, fused);
  ASSERT_GT(n, 150u);
  std::cout << "fused vs camera rms " << rms * 1e3 << " mm over " << n << " frames\n";
  RecordProperty("fused_vs_camera_rms_m", std::to_string(rms));
  EXPECT_LT(rms, 2e-3);
  EXPECT_NE(slurp(dir.path() / "fused.err").find(" 0 rejected, 0 resets"), std::string::npos);
}

// A recording played back through the file sources (a video that ends = a camera that stops
// delivering frames) records again to the same poses.
TEST(LiveApp, FileSourcesReplayARecording) {
  test::TempDir dir;
  const auto a = dir.path() / "a", b = dir.path() / "b";
  ASSERT_EQ(omniloc(dir, "a", "live --camera sim:circle --encoders sim --headless --speed 0 --duration 2 --record " +
                                  a.string()),
            0);
  ASSERT_EQ(omniloc(dir, "b", "live --camera " + (a / "video.mkv").string() + " --encoders file:" +
                                  (a / "encoders.csv").string() + " --platform " + (a / "platform.yaml").string() +
                                  " --camera-model " + (a / "camera.yaml").string() +
                                  " --headless --speed 0 --record " + b.string()),
            0);
  EXPECT_NE(slurp(dir.path() / "b.err").find("camera stopped delivering frames after"), std::string::npos);
  EXPECT_EQ(slurp(a / "encoders.csv"), slurp(b / "encoders.csv"));
  ASSERT_EQ(omniloc(dir, "ta", "track " + a.string() + " --out " + (dir.path() / "ta.tum").string()), 0);
  ASSERT_EQ(omniloc(dir, "tb", "track " + b.string() + " --out " + (dir.path() / "tb.tum").string()), 0);
  const data::Trajectory ta = data::readTum(dir.path() / "ta.tum"), tb = data::readTum(dir.path() / "tb.tum");
  ASSERT_EQ(ta.size(), tb.size());
  ASSERT_GT(ta.size(), 50u);
  // The file source's clock is k / fps, so only the poses are compared.
  for (size_t k = 0; k < ta.size(); ++k) EXPECT_LT(std::hypot(ta.T_world_body[k].x - tb.T_world_body[k].x,
                                                              ta.T_world_body[k].y - tb.T_world_body[k].y), 1e-4);
}

// scripts/send-encoders.py streams a recording's encoders.csv over UDP into a live run that
// plays the recording's video: the new recording holds the same samples.
TEST(LiveApp, ReferenceSenderOverUdp) {
  test::TempDir dir;
  const auto a = dir.path() / "a", b = dir.path() / "b";
  ASSERT_EQ(omniloc(dir, "a", "live --camera sim:square --encoders sim --headless --speed 0 --duration 3 --record " +
                                  a.string()),
            0);
  int fd = -1;
  const int port = test::boundUdpPort(fd);
  ::close(fd);
  // Sender at twice real time from 1 s on (done at ~2.5 s), video at half speed (6 s).
  const std::string send = "(sleep 1; python3 " + (test::sourceDir() / "scripts/send-encoders.py").string() + " " +
                           (a / "encoders.csv").string() + " --udp 127.0.0.1:" + std::to_string(port) +
                           " --speed 2) & ";
  const std::string cmd = send + OMNILOC_BINARY + " live --camera " + (a / "video.mkv").string() + " --encoders udp:" +
                          std::to_string(port) + " --platform " + (a / "platform.yaml").string() + " --camera-model " +
                          (a / "camera.yaml").string() + " --headless --speed 0.5 --record " + b.string() + " > " +
                          (dir.path() / "b.out").string() + " 2> " + (dir.path() / "b.err").string() + "; s=$?; wait; exit $s";
  const int status = std::system(cmd.c_str());
  std::cout << slurp(dir.path() / "b.err");
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0);
  EXPECT_EQ(slurp(a / "encoders.csv"), slurp(b / "encoders.csv"));
}

// --control: the simulated platform driven on the live estimate follows the square within a
// few mm, measured independently by `omniloc track` on the recording against the reference;
// with the feedback gain near zero (feedforward through the nominal Jacobian only) the error is
// several times larger.
double trackedRmsVsReference(const test::TempDir& dir, const std::string& name, double gain) {
  const auto rec = dir.path() / name;
  EXPECT_EQ(omniloc(dir, name, "live --camera sim:square --encoders sim --control square --control-gain " +
                                   std::to_string(gain) + " --headless --speed 0 --duration 8 --record " + rec.string()),
            0);
  const sim::ScenarioConfig c = sim::makeScenario("square", 1);
  EXPECT_EQ(omniloc(dir, name + "-track", "track " + rec.string() + " --time-offset " +
                                              std::to_string(c.camera.time_offset_s) + " --out " +
                                              (dir.path() / (name + ".tum")).string()),
            0);
  const data::Trajectory tr = data::readTum(dir.path() / (name + ".tum"));
  double se = 0;
  size_t n = 0;
  for (size_t k = 0; k < tr.size(); ++k) {
    if (tr.t_s[k] < 1.0) continue;
    const Eigen::Vector3d x_d = c.reference.sample(tr.t_s[k]).x_world;
    se += std::pow(tr.T_world_body[k].x - x_d(0), 2) + std::pow(tr.T_world_body[k].y - x_d(1), 2), ++n;
  }
  EXPECT_GT(n, 200u);  // 7 s at 30 fps: one and a half sides
  return std::sqrt(se / static_cast<double>(std::max<size_t>(n, 1)));
}

TEST(LiveApp, ControlClosesTheLoopOnTheLiveEstimate) {
  test::TempDir dir;
  const double closed = trackedRmsVsReference(dir, "closed", 5.0);
  const double open = trackedRmsVsReference(dir, "open", 1e-3);
  std::cout << "tracked rms vs reference: closed loop " << closed * 1e3 << " mm, feedforward only " << open * 1e3
            << " mm\n";
  RecordProperty("closed_loop_rms_m", std::to_string(closed));
  RecordProperty("feedforward_rms_m", std::to_string(open));
  EXPECT_LT(closed, 3e-3);
  EXPECT_GT(open, 3 * closed);
}

// Ctrl-C mid-run: the loop finishes the frame, closes the files, exits 0; the folder tracks.
TEST(LiveApp, SigintLeavesAValidRecording) {
  test::TempDir dir;
  const auto rec = dir.path() / "rec";
  const std::string cmd = "timeout --preserve-status -s INT 8 " + std::string(OMNILOC_BINARY) +
                          " live --camera sim:square --encoders sim --headless --speed 1 --record " + rec.string() +
                          " > /dev/null 2> " + (dir.path() / "err.txt").string();
  const int status = std::system(cmd.c_str());
  std::cout << slurp(dir.path() / "err.txt");
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(slurp(dir.path() / "err.txt").find("interrupted: closing files"), std::string::npos);
  ASSERT_EQ(omniloc(dir, "track", "track " + rec.string() + " --out " + (dir.path() / "t.tum").string()), 0);
  EXPECT_GT(data::readTum(dir.path() / "t.tum").size(), 10u);
}

TEST(LiveApp, BadSourcesExitNonZeroWithOneMessage) {
  test::TempDir dir;
  EXPECT_EQ(omniloc(dir, "dev", "live --camera /dev/video99 --encoders udp:5999 --platform " +
                                    (test::sourceDir() / "tests/live/platform.yaml").string() + " --camera-model " +
                                    (test::sourceDir() / "tests/live/camera.yaml").string() + " --headless"),
            2);
  EXPECT_EQ(slurp(dir.path() / "dev.err"), "omniloc: error: /dev/video99: --camera: no such device\n");
  EXPECT_EQ(omniloc(dir, "scen", "live --camera sim:nope --encoders sim --headless"), 2);
  EXPECT_NE(slurp(dir.path() / "scen.err").find("omniloc: error: --camera: sim:nope: "), std::string::npos);
  // A camera whose frames are not the size camera.yaml describes.
  {
    cv::VideoWriter w((dir.path() / "small.mkv").string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'),
                      30, cv::Size(320, 240), false);
    ASSERT_TRUE(w.isOpened());
    for (int k = 0; k < 3; ++k) w.write(cv::Mat(240, 320, CV_8UC1, cv::Scalar(15)));
  }
  const std::string camera_yaml = (test::sourceDir() / "tests/live/camera.yaml").string();
  EXPECT_EQ(omniloc(dir, "size", "live --camera " + (dir.path() / "small.mkv").string() + " --encoders udp:0 --platform " +
                                     (test::sourceDir() / "tests/live/platform.yaml").string() + " --camera-model " +
                                     camera_yaml + " --headless"),
            2);
  EXPECT_EQ(slurp(dir.path() / "size.err"), "omniloc: error: --encoders: udp:0: port must be an integer in 1..65535\n");
  int fd = -1;
  const int port = test::boundUdpPort(fd);
  ::close(fd);
  EXPECT_EQ(omniloc(dir, "size", "live --camera " + (dir.path() / "small.mkv").string() + " --encoders udp:" +
                                     std::to_string(port) + " --platform " +
                                     (test::sourceDir() / "tests/live/platform.yaml").string() + " --camera-model " +
                                     camera_yaml + " --headless"),
            2);
  EXPECT_EQ(slurp(dir.path() / "size.err"), "omniloc: error: " + camera_yaml + ": image_width: 640x480 but " +
                                                (dir.path() / "small.mkv").string() + " delivers 320x240 frames\n");
  // Garbage from the start: aborted after --max-bad-lines in a row.
  const auto garbage = dir.write("garbage.csv", "t,enc1,enc2,enc3,enc4\nhello\nworld\nfoo\n");
  EXPECT_EQ(omniloc(dir, "garbage", "live --camera sim:square --encoders file:" + garbage.string() +
                                        " --headless --speed 0 --duration 1 --max-bad-lines 3"),
            2);
  EXPECT_NE(slurp(dir.path() / "garbage.err")
                .find("omniloc: error: " + garbage.string() + ":4: t: not a finite number: \"foo\" (3 malformed lines"),
            std::string::npos);
  // One bad line mid-stream: reported, skipped, counted; the run goes on.
  const auto one = dir.write("one.csv", "t,enc1,enc2,enc3,enc4\n0.0,0,0,0,0\n0.005,0,0,1x,0\n0.010,0,0,0,0\n");
  EXPECT_EQ(omniloc(dir, "one", "live --camera sim:square --encoders file:" + one.string() +
                                    " --headless --speed 0 --duration 1"),
            0);
  const std::string err = slurp(dir.path() / "one.err");
  EXPECT_NE(err.find(one.string() + ":3: enc3: not an integer: \"1x\" (line skipped)"), std::string::npos);
  EXPECT_NE(err.find("1 malformed encoder lines skipped"), std::string::npos);
}

}  // namespace
}  // namespace omniloc
