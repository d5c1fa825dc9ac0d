// Driving a robot from `omniloc live`: the command line protocol, the sinks, and the loop end to
// end on loopback against the reference robot program (scripts/robot-sim.py): a square on
// odometry feedback, the same with lost and reordered encoder datagrams, and the watchdog when
// the robot program dies.
#include <omniloc/data/error.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/live/commands.h>
#include <omniloc/live/sources.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/temp_dir.h"
#include "support/trajectory_rms.h"
#include "support/udp_port.h"

namespace omniloc {
namespace {

using test::slurp;

using test::freeUdpPorts;
int freeUdpPort() { return freeUdpPorts(1)[0]; }

TEST(WheelCommands, LinesRoundTripAndErrorsNameTheField) {
  const live::WheelCommand c{17, 3.21, {1.2345678, -0.5, 0.0, -0.0}};
  const std::string line = live::formatCommand(c);
  EXPECT_EQ(line, "17,3.210000,1.234568,-0.500000,0.000000,0.000000\n");
  std::string error;
  const auto back = live::parseCommand(line, 4, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->seq, 17u);
  EXPECT_DOUBLE_EQ(back->t_encoder_s, 3.21);
  EXPECT_DOUBLE_EQ(back->rate_radps[0], 1.234568);
  EXPECT_FALSE(back->isStop());
  EXPECT_TRUE((live::WheelCommand{0, 0, {0, 0, 0}}).isStop());
  EXPECT_FALSE(live::parseCommand("1,2,3", 4, &error));
  EXPECT_EQ(error, "3 fields, expected 6 (seq, t and 4 wheel rates)");
  EXPECT_FALSE(live::parseCommand("-1,0,0,0,0,0", 4, &error));
  EXPECT_EQ(error, "seq: not an unsigned integer: \"-1\"");
  EXPECT_FALSE(live::parseCommand("1,0,0,nan,0,0", 4, &error));
  EXPECT_EQ(error, "w2: not a finite number: \"nan\"");
}

TEST(WheelCommands, SinksOpenOrSayWhyNot) {
  test::expectError<data::InputError>([] { live::openCommandSink("udp:127.0.0.1:x"); },
                                      "--commands: udp:127.0.0.1:x: port must be an integer in 1..65535");
  test::expectError<data::InputError>([] { live::openCommandSink("udp:5006"); },
                                      "--commands: udp:5006: expected udp:HOST:PORT");
  test::expectError<data::InputError>([] { live::openCommandSink("tcp:host:1"); },
                                      "--commands: tcp:host:1: expected udp:HOST:PORT, serial:DEVICE[:BAUD] or file:PATH");
  test::expectError<data::InputError>([] { live::openCommandSink("serial:/dev/nonexistent-tty"); },
                                      "/dev/nonexistent-tty: --commands: cannot open serial port: No such file or directory");
  test::expectError<data::InputError>([] { live::openCommandSink("serial:/dev/null"); },
                                      "/dev/null: --commands: not a serial port: Inappropriate ioctl for device");
  try {
    live::openCommandSink("udp:no-such-host.invalid:5006");
    ADD_FAILURE() << "no error for an unknown host";
  } catch (const data::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--commands: udp:no-such-host.invalid:5006: unknown host \"no-such-host.invalid\""),
              std::string::npos)
        << e.what();
  }
}

// One datagram per line; a file sink appends the same lines.
TEST(WheelCommands, UdpAndFileSinksCarryTheLines) {
  const int port = freeUdpPort();
  const int rx = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(rx, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  test::TempDir dir;
  {
    auto udp = live::openCommandSink("udp:localhost:" + std::to_string(port));
    auto file = live::openCommandSink("file:" + (dir.path() / "cmd.txt").string());
    for (uint64_t k = 0; k < 3; ++k) {
      const live::WheelCommand c{k, 0.01 * static_cast<double>(k), {1.0, 2.0, 3.0, 4.0 * static_cast<double>(k)}};
      udp->send(c);
      file->send(c);
    }
  }
  std::string got;
  char buf[256];
  for (int k = 0; k < 3; ++k) {
    const ssize_t n = ::recv(rx, buf, sizeof buf, 0);
    ASSERT_GT(n, 0);
    EXPECT_EQ(buf[n - 1], '\n');
    EXPECT_EQ(std::count(buf, buf + n, '\n'), 1);
    got.append(buf, static_cast<size_t>(n));
  }
  ::close(rx);
  EXPECT_EQ(got, "0,0.000000,1.000000,2.000000,3.000000,0.000000\n1,0.010000,1.000000,2.000000,3.000000,4.000000\n"
                 "2,0.020000,1.000000,2.000000,3.000000,8.000000\n");
  EXPECT_EQ(slurp(dir.path() / "cmd.txt"), got);
}

// A serial sink on a pseudo terminal: the lines arrive as written; a command rate the baud
// cannot carry is refused before anything is sent.
TEST(WheelCommands, SerialSinkOnAPseudoTerminalAndItsBandwidth) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  const std::string slave = ::ptsname(master);
  {
    auto sink = live::openCommandSink("serial:" + slave + ":115200", 100, 4);
    sink->send({0, 1.5, {1, -2, 3, -4}});
    sink->send({1, 1.51, {0, 0, 0, 0}});
  }
  std::string got;
  char buf[256];
  for (int i = 0; i < 100 && std::count(got.begin(), got.end(), '\n') < 2; ++i) {
    const ssize_t n = ::read(master, buf, sizeof buf);
    if (n > 0) got.append(buf, static_cast<size_t>(n));
  }
  ::close(master);
  EXPECT_EQ(got, "0,1.500000,1.000000,-2.000000,3.000000,-4.000000\n1,1.510000,0.000000,0.000000,0.000000,0.000000\n");
  // 100 lines/s of 4 wheels ~ 6800 bytes/s; 9600 baud carries 960.
  test::expectError<data::InputError>(
      [&] { live::openCommandSink("serial:/dev/ptmx:9600", 100, 4); },
      "--commands: serial:/dev/ptmx:9600: 100 command lines a second of 4 wheels need ~6800 bytes/s, more than 80 % of "
      "the 960 bytes/s of 9600 baud: lower --command-rate or raise the baud");
}

// UDP reordering: an older sample after a newer one is late, dropped and counted, not malformed.
TEST(WheelCommands, LateUdpLinesAreCountedNotMalformed) {
  live::EncoderLineParser udp("udp:1", 4, 3, true), serial("serial", 4, 3, false);
  for (live::EncoderLineParser* p : {&udp, &serial}) {
    ASSERT_TRUE(p->parse("0.002,1,1,1,1"));
    EXPECT_FALSE(p->parse("0.001,0,0,0,0"));
    ASSERT_TRUE(p->parse("0.003,2,2,2,2"));
  }
  EXPECT_EQ(udp.late(), 1u);
  EXPECT_EQ(udp.malformed(), 0u);
  EXPECT_EQ(serial.late(), 0u);
  EXPECT_EQ(serial.malformed(), 1u);
}

struct Truth {
  nlohmann::json summary;
  std::vector<Eigen::Vector3d> trajectory;  // x, y, phi at 100 Hz
};

Truth readTruth(const std::filesystem::path& json, const std::filesystem::path& csv) {
  Truth t;
  std::ifstream j(json);
  EXPECT_TRUE(j) << json;
  if (j) t.summary = nlohmann::json::parse(j);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    double v[4];
    char comma;
    std::istringstream ss(line);
    ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3];
    t.trajectory.emplace_back(v[1], v[2], v[3]);
  }
  return t;
}

double segmentDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d d = b - a;
  const double u = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (p - a - u * d).norm();
}

struct SquareRun {
  int live_status = -1;
  std::string live_err;
  Truth truth;
  double final_error_m = 0, worst_corner_m = 0, max_cross_track_m = 0;
};

// The reference robot program plays the platform of tests/live/platform.yaml (1 kHz encoders,
// 20 ms wheel servos) and `omniloc live --camera none` drives square:0.3 on odometry feedback.
SquareRun driveSquare(const test::TempDir& dir, const std::string& robot_faults) {
  const std::vector<int> ports = freeUdpPorts(2);
  const int enc = ports[0], cmd = ports[1];
  const std::string platform = (test::sourceDir() / "tests/live/platform.yaml").string();
  const auto p = [&](const char* name) { return (dir.path() / name).string(); };
  const std::string robot = "python3 " + (test::sourceDir() / "scripts/robot-sim.py").string() + " --platform " +
                            platform + " --commands-port " + std::to_string(cmd) + " --encoders 127.0.0.1:" +
                            std::to_string(enc) + " --duration 13 --truth " + p("truth.json") + " --trajectory " +
                            p("truth.csv") + " " + robot_faults + " 2> " + p("robot.err") + " & ";
  const std::string live = std::string(OMNILOC_BINARY) + " live --camera none --encoders udp:" + std::to_string(enc) +
                           " --commands udp:127.0.0.1:" + std::to_string(cmd) + " --platform " + platform +
                           " --control square:0.3 --watchdog 0.5 --command-log " + p("commands.txt") +
                           " --headless > " + p("live.tum") + " 2> " + p("live.err");
  const int status = std::system((robot + live + "; s=$?; wait; exit $s").c_str());
  SquareRun r;
  r.live_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.live_err = slurp(p("live.err"));
  std::cout << r.live_err << slurp(p("robot.err"));
  r.truth = readTruth(p("truth.json"), p("truth.csv"));
  if (r.truth.trajectory.empty()) return r;
  const std::vector<Eigen::Vector2d> corners{{0, 0}, {0.3, 0}, {0.3, 0.3}, {0, 0.3}, {0, 0}};
  r.final_error_m = r.truth.trajectory.back().head<2>().norm();
  for (size_t c = 1; c < corners.size(); ++c) {
    double nearest = 1e9;
    for (const Eigen::Vector3d& x : r.truth.trajectory) nearest = std::min(nearest, (x.head<2>() - corners[c]).norm());
    r.worst_corner_m = std::max(r.worst_corner_m, nearest);
  }
  for (const Eigen::Vector3d& x : r.truth.trajectory) {
    double d = 1e9;
    for (size_t c = 1; c < corners.size(); ++c) d = std::min(d, segmentDistance(x.head<2>(), corners[c - 1], corners[c]));
    r.max_cross_track_m = std::max(r.max_cross_track_m, d);
  }
  std::cout << "true final error " << 1e3 * r.final_error_m << " mm, worst corner " << 1e3 * r.worst_corner_m
            << " mm, max cross-track " << 1e3 * r.max_cross_track_m << " mm\n";
  return r;
}

void expectStopLast(const std::filesystem::path& commands) {
  std::istringstream in(slurp(commands));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  ASSERT_GE(lines.size(), 3u);
  std::string error;
  for (size_t k = lines.size() - 3; k < lines.size(); ++k) {
    const auto c = live::parseCommand(lines[k], 4, &error);
    ASSERT_TRUE(c) << lines[k] << ": " << error;
    EXPECT_TRUE(c->isStop()) << lines[k];
    EXPECT_EQ(c->seq, k);
  }
}

// Acceptance (issue 17): within 5 mm of the target on odometry feedback. Measured on the idle
// machine: final 0.008 mm, corners 0.09 mm, cross-track 2.2 mm (the servo lag at the corners).
TEST(RobotLoop, DrivesASquareOverUdpWithTheReferenceRobot) {
  test::TempDir dir;
  const SquareRun r = driveSquare(dir, "");
  ASSERT_EQ(r.live_status, 0);
  EXPECT_NE(r.live_err.find("path done"), std::string::npos);
  ASSERT_GT(r.truth.trajectory.size(), 1000u);
  EXPECT_LT(r.final_error_m, 0.05e-3);
  EXPECT_LT(r.worst_corner_m, 0.3e-3);
  EXPECT_LT(r.max_cross_track_m, 3e-3);
  EXPECT_EQ(r.truth.summary["bad_commands"], 0);
  EXPECT_EQ(r.truth.summary["timeouts"], 0);
  expectStopLast(dir.path() / "commands.txt");
}

// 5 % of the encoder datagrams lost and 2 % sent after the next one: counters are cumulative,
// so nothing is lost but rate; the late ones are counted. Acceptance: within 10 mm.
TEST(RobotLoop, LostAndReorderedEncoderDatagramsStillReachTheTarget) {
  test::TempDir dir;
  const SquareRun r = driveSquare(dir, "--drop 0.05 --reorder 0.02 --seed 3");
  ASSERT_EQ(r.live_status, 0);
  EXPECT_GT(r.truth.summary["dropped"].get<int>(), 300);
  EXPECT_GT(r.truth.summary["reordered"].get<int>(), 100);
  EXPECT_EQ(r.live_err.find(" 0 late datagrams"), std::string::npos) << "late datagrams not counted";
  EXPECT_LT(r.final_error_m, 0.05e-3);
  EXPECT_LT(r.worst_corner_m, 0.5e-3);
  EXPECT_LT(r.max_cross_track_m, 3e-3);
  expectStopLast(dir.path() / "commands.txt");
}

// The robot program killed mid-path: live sends the stop, names the cause and exits 4 within
// the watchdog time (0.5 s here): measured 0.501 s of silence at the stop, exit 0.517 s after the kill.
TEST(RobotLoop, WatchdogStopsTheRobotWhenItsProgramDies) {
  test::TempDir dir;
  const std::vector<int> ports = freeUdpPorts(2);
  const int enc = ports[0], cmd = ports[1];
  const std::string platform = (test::sourceDir() / "tests/live/platform.yaml").string();
  const auto p = [&](const char* name) { return (dir.path() / name).string(); };
  const std::string script =
      "python3 " + (test::sourceDir() / "scripts/robot-sim.py").string() + " --platform " + platform +
      " --commands-port " + std::to_string(cmd) + " --encoders 127.0.0.1:" + std::to_string(enc) + " 2> " + p("robot.err") +
      " & robot=$!; " + OMNILOC_BINARY + " live --camera none --encoders udp:" + std::to_string(enc) +
      " --commands udp:127.0.0.1:" + std::to_string(cmd) + " --platform " + platform +
      " --control square:0.3 --watchdog 0.5 --command-log " + p("commands.txt") + " 2> " + p("live.err") +
      " & live=$!; sleep 3; kill -9 $robot; date +%s.%N > " + p("killed") + "; wait $live; s=$?; date +%s.%N > " +
      p("exited") + "; exit $s";
  const int status = std::system(("bash -c '" + script + "'").c_str());
  std::cout << slurp(p("live.err"));
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 4);
  // The stop is decided within the watchdog time plus one 2 ms poll (the gap live reports);
  // the process then exits (a sanitizer build checks for leaks at exit: a looser bound).
  const double took = std::stod(slurp(p("exited"))) - std::stod(slurp(p("killed")));
  const std::string err = slurp(p("live.err")),
                    what = "[error] stopped: watchdog: no encoder sample from udp:" + std::to_string(enc) + " for ";
  const size_t at = err.find(what);
  ASSERT_NE(at, std::string::npos);
  const double gap = std::stod(err.substr(at + what.size()));
  std::cout << "stream gap at the stop " << gap << " s, kill -> exit " << took << " s\n";
  EXPECT_GE(gap, 0.5);
  EXPECT_LT(gap, 0.5 + 0.02);
  EXPECT_GT(took, 0.45);
  EXPECT_LT(took, 0.5 + 1.5);
  expectStopLast(dir.path() / "commands.txt");
}

TEST(RobotLoop, BadFlagsAreOneClearError) {
  test::TempDir dir;
  const std::string platform = (test::sourceDir() / "tests/live/platform.yaml").string();
  auto run = [&](const std::string& args) {
    const std::string cmd = std::string(OMNILOC_BINARY) + " live " + args + " > /dev/null 2> " + (dir.path() / "err").string();
    const int status = std::system(cmd.c_str());
    return std::make_pair(WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(dir.path() / "err"));
  };
  auto [code, err] = run("--camera none --encoders udp:0 --commands udp:127.0.0.1:9 --platform " + platform);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(err, "omniloc: error: --control: --commands needs the path to drive: --control square:0.5 (or line:DX,DY, "
                 "spin:DEG, paper-exp1, paper-exp2)\n");
  std::tie(code, err) = run("--camera none --encoders udp:0 --commands udp:127.0.0.1:9 --control square:x --platform " + platform);
  EXPECT_EQ(code, 2);
  EXPECT_EQ(err, "omniloc: error: --control: square:x: path \"square:x\": not a finite number: \"x\" (square:SIDE, "
                 "line:DX,DY, spin:DEG, paper-exp1, paper-exp2)\n");
  std::tie(code, err) = run("--camera sim:square --encoders sim --commands udp:127.0.0.1:9 --control square:1");
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("drives a real robot, not the simulator"), std::string::npos) << err;
  // No encoder sample at all: exit 4 after --start-timeout, the stop sent anyway.
  const int port = freeUdpPort();
  std::tie(code, err) = run("--camera none --encoders udp:" + std::to_string(port) +
                            " --commands file:" + (dir.path() / "c.txt").string() +
                            " --control square:0.3 --start-timeout 0.3 --platform " + platform);
  EXPECT_EQ(code, 4);
  EXPECT_NE(err.find("[error] stopped: no encoder sample from udp:" + std::to_string(port) + " within 0.3 s of the start"),
            std::string::npos)
      << err;
  EXPECT_EQ(slurp(dir.path() / "c.txt"), "0,0.000000,0.000000,0.000000,0.000000,0.000000\n"
                                         "1,0.000000,0.000000,0.000000,0.000000,0.000000\n"
                                         "2,0.000000,0.000000,0.000000,0.000000,0.000000\n");
}

// --camera none without commands: the live estimate is dead reckoning through the same
// kinematics as `omniloc replay`'s odometry; on a bundled real OptiOdom run (general wheel
// layout, no video), started at replay's first pose, the two agree to the printed precision.
TEST(RobotLoop, TrackingOnlyIsReplaysOdometryOnARealRun) {
  test::TempDir dir;
  const auto src = test::optiodomDir();
  const auto p = [&](const char* name) { return (dir.path() / name).string(); };
  auto run = [&](const std::string& args) {
    const int status = std::system((std::string(OMNILOC_BINARY) + " " + args + " 2> " + p("err")).c_str());
    std::cout << slurp(p("err"));
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  ASSERT_EQ(run("import optiodom " + (src / "080920201205_run-01.csv").string() + " --metadata " +
                (src / "080920201205_metadata.csv").string() + " --out " + p("runs")),
            0);
  const std::string rec = p("runs") + "/run-01";
  ASSERT_EQ(run("replay " + rec + " --out " + p("replay") + " --quiet"), 0);
  const data::Trajectory odo = data::readTum(dir.path() / "replay/odometry.tum");
  ASSERT_GT(odo.size(), 1000u);
  const mrpt::math::TPose2D& x0 = odo.T_world_body[0];
  ASSERT_EQ(run(fmt::format("live --camera none --encoders file:{}/encoders.csv --platform {}/platform.yaml --speed 0 "
                            "--headless --start-pose {:.12f} {:.12f} {:.12f} > {}",
                            rec, rec, x0.x, x0.y, x0.phi * 180 / M_PI, p("live.tum"))),
            0);
  const data::Trajectory lv = data::readTum(dir.path() / "live.tum");
  ASSERT_GT(lv.size(), 500u);
  size_t matched = 0;
  double worst = 0;
  for (size_t k = 0, j = 0; k < lv.size(); ++k) {
    while (j < odo.size() && odo.t_s[j] < lv.t_s[k] - 1e-7) ++j;
    if (j == odo.size() || std::abs(odo.t_s[j] - lv.t_s[k]) > 1e-7) continue;
    ++matched;
    worst = std::max({worst, std::abs(lv.T_world_body[k].x - odo.T_world_body[j].x),
                      std::abs(lv.T_world_body[k].y - odo.T_world_body[j].y)});
  }
  std::cout << matched << " of " << lv.size() << " live poses matched, worst difference " << worst << " m\n";
  EXPECT_EQ(matched, lv.size());
  EXPECT_LT(worst, 2e-9);  // the TUM files' 1e-9 m precision
}

// With a camera the loop reads frames on their own thread and feeds the EKF: a dry run (file
// sink) of a 4 s recording of sim:square, camera and encoders played from their files at real
// speed. The fused estimate at each command is compared with `omniloc track`'s poses of the same
// video (encoder clock): measured 0.62 mm rms, every frame a pose.
TEST(RobotLoop, FusedFeedbackFromACameraOnItsOwnThread) {
  test::TempDir dir;
  const auto p = [&](const char* name) { return (dir.path() / name).string(); };
  auto run = [&](const std::string& args) {
    const int status = std::system((std::string(OMNILOC_BINARY) + " " + args + " 2> " + p("err")).c_str());
    std::cout << slurp(p("err"));
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  };
  const std::string a = p("a");
  ASSERT_EQ(run("live --camera sim:square --encoders sim --headless --speed 0 --duration 4 --record " + a + " > /dev/null"), 0);
  // The file camera's clock is k / fps; the recording's first frame is at 0.0165 s and the
  // simulator's offset is 0.0375 s.
  ASSERT_EQ(run("track " + a + " --time-offset 0.0375 --out " + p("track.tum")), 0);
  ASSERT_EQ(run("live --camera " + a + "/video.mkv --encoders file:" + a + "/encoders.csv --platform " + a +
                "/platform.yaml --camera-model " + a + "/camera.yaml --time-offset 0.054 --headless --commands file:" +
                p("c.txt") + " --control line:0.1,0 > " + p("fused.tum")),
            0);
  const std::string err = slurp(p("err"));
  EXPECT_NE(err.find("path done"), std::string::npos);
  const size_t at = err.find(" frames, ");
  ASSERT_NE(at, std::string::npos);
  const size_t frames = std::stoul(err.substr(err.rfind(' ', at - 1) + 1));
  const size_t poses = std::stoul(err.substr(at + 9));
  EXPECT_GT(frames, 80u);  // 3 s of the 4 s video at 30 fps (the path and settle)
  EXPECT_EQ(poses, frames);
  const data::Trajectory track = data::readTum(p("track.tum")), fused = data::readTum(p("fused.tum"));
  ASSERT_GT(fused.size(), 200u);
  const test::PositionRms e = test::positionRms(track, fused);
  ASSERT_GT(e.n, 200u);
  std::cout << "fused (camera thread) vs track rms " << 1e3 * e.rms_m << " mm over " << e.n << " commands\n";
  EXPECT_LT(e.rms_m, 1.0e-3);
}

}  // namespace
}  // namespace omniloc
