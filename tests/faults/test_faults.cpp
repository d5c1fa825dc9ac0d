// Fault injection on full runs of the omniloc binary (issue 10, docs/robustness.md): each
// test corrupts a freshly simulated recording in one way and checks the documented
// behaviour: an error naming file:line: field and exit status 2, or a reported repair with
// outputs that are complete (one pose per kept sample), close to the clean run, and free of
// NaN/inf (every written file is scanned).

#include <omniloc/data/trajectory.h>
#include <omniloc/vision/led_pose.h>

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <sys/wait.h>

#include "support/temp_dir.h"

namespace omniloc::test {
namespace {

namespace fs = std::filesystem;
using Lines = std::vector<std::string>;

struct CmdResult {
  int status = -1;
  std::string output;  // stdout and stderr
};

CmdResult omniloc(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(OMNILOC_BINARY) + " " + args + " > " + log.string() + " 2>&1";
  const int raw = std::system(cmd.c_str());
  CmdResult r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128;
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  r.output = ss.str();
  return r;
}

Lines readLines(const fs::path& p) {
  std::ifstream in(p);
  Lines out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

void writeLines(const fs::path& p, const Lines& lines) {
  std::ofstream out(p);
  for (const std::string& l : lines) out << l << '\n';
}

Lines split(const std::string& line) {
  Lines f;
  std::stringstream ss(line);
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  return f;
}

std::string join(const Lines& f) {
  std::string s;
  for (size_t i = 0; i < f.size(); ++i) s += (i ? "," : "") + f[i];
  return s;
}

// True when `line` holds a token nan / inf / infinity (any case, optional sign). A hand scan:
// std::regex trips GCC 12's -Wmaybe-uninitialized under the asan preset.
bool hasNonFinite(std::string line) {
  for (char& c : line) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  auto letter = [&](size_t i) { return i < line.size() && std::isalpha(static_cast<unsigned char>(line[i])); };
  for (const std::string word : {"nan", "inf", "infinity"})
    for (size_t at = line.find(word); at != std::string::npos; at = line.find(word, at + 1))
      if ((at == 0 || !letter(at - 1)) && !letter(at + word.size())) return true;
  return false;
}

// No NaN or infinity in any file under `dir` (written numbers are plain decimals).
void expectNoNonFinite(const fs::path& dir) {
  size_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().filename() == "log.txt") continue;
    ++files;
    std::ifstream in(e.path());
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) EXPECT_FALSE(hasNonFinite(line)) << e.path() << ":" << n << ": " << line;
  }
  EXPECT_GT(files, 0u) << dir;
}

TEST(NonFiniteScan, FindsNanAndInfTokensOnly) {
  EXPECT_TRUE(hasNonFinite("0.1,nan,2"));
  EXPECT_TRUE(hasNonFinite("1 -inf 2"));
  EXPECT_TRUE(hasNonFinite("x: .NaN"));
  EXPECT_TRUE(hasNonFinite("Infinity"));
  EXPECT_FALSE(hasNonFinite("info,finance,0.25"));
  EXPECT_FALSE(hasNonFinite("1.5e-3 2 3"));
}

class Faults : public ::testing::Test {
 protected:
  // One simulated recording (square, 3 s, 200 Hz encoders, 16-bit counters) and its clean
  // replay, shared by the tests; each test works on a copy.
  static void SetUpTestSuite() {
    base_ = new TempDir;
    const fs::path sim = base_->path() / "sim";
    ASSERT_EQ(omniloc("sim --scenario square --seed 3 --duration 3 --no-video --out " + sim.string(),
                      base_->path() / "sim.log").status, 0);
    ASSERT_EQ(omniloc("replay " + sim.string() + " --robust --out " + (base_->path() / "clean").string(),
                      base_->path() / "clean.log").status, 0);
    clean_ = new data::Trajectory(data::readTum(base_->path() / "clean/odometry.tum"));
  }
  static void TearDownTestSuite() {
    delete clean_;
    delete base_;
  }

  void SetUp() override {
    fs::copy(base_->path() / "sim", dir_.path() / "in");
    encoders_ = readLines(in() / "encoders.csv");
    ASSERT_GT(encoders_.size(), 500u);
  }
  fs::path in() const { return dir_.path() / "in"; }
  fs::path out() const { return dir_.path() / "out"; }
  void saveEncoders() const { writeLines(in() / "encoders.csv", encoders_); }
  CmdResult replay(const std::string& flags = "--robust") const {
    return omniloc("replay " + in().string() + " " + flags + " --out " + out().string(), dir_.path() / "log.txt");
  }
  // Replay must succeed with finite outputs; returns glitches.csv rows (without header).
  Lines replayOk(const std::string& flags = "--robust") const {
    const CmdResult r = replay(flags);
    EXPECT_EQ(r.status, 0) << r.output;
    expectNoNonFinite(out());
    Lines g = readLines(out() / "glitches.csv");
    EXPECT_EQ(g.at(0), "sample,last_sample,kind,wheel,detail");
    g.erase(g.begin());
    return g;
  }
  void expectError(const CmdResult& r, const std::string& where) const {
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("omniloc: error: " + where), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(out() / "odometry.tum"));
  }
  // Final pose distance to the clean run [m].
  double finalOffset() const {
    const data::Trajectory t = data::readTum(out() / "odometry.tum");
    return std::hypot(t.T_world_body.back().x - clean_->T_world_body.back().x,
                      t.T_world_body.back().y - clean_->T_world_body.back().y);
  }
  size_t poses() const { return data::readTum(out() / "odometry.tum").size(); }

  static TempDir* base_;
  static data::Trajectory* clean_;
  TempDir dir_;
  Lines encoders_;  // header + rows; row k of the log is encoders_[k + 1], file line k + 2
};
TempDir* Faults::base_ = nullptr;
data::Trajectory* Faults::clean_ = nullptr;

TEST_F(Faults, CleanRunHasNoGlitchesAndFiniteOutputs) {
  EXPECT_TRUE(replayOk().empty());
  EXPECT_EQ(poses(), encoders_.size() - 1);
  EXPECT_LT(finalOffset(), 1e-12);
  // The motion is real: the platform moved more than 10 cm.
  EXPECT_GT(std::hypot(clean_->T_world_body.back().x, clean_->T_world_body.back().y), 0.1);
}

TEST_F(Faults, StuckCounterIsReportedAndExcluded) {
  // Wheel 2 frozen over rows 200..260 (0.3 s of motion), then it resumes with its true count.
  const std::string frozen = split(encoders_[200])[2];
  for (size_t k = 200; k <= 260; ++k) {
    Lines f = split(encoders_[k]);
    f[2] = frozen;
    encoders_[k] = join(f);
  }
  saveEncoders();
  const Lines g = replayOk();
  bool stuck = false;
  for (const std::string& row : g) stuck |= row.find(",stuck,2,") != std::string::npos;
  EXPECT_TRUE(stuck) << "glitches.csv has no stuck run of wheel 2";
  EXPECT_EQ(poses(), encoders_.size() - 1);  // nothing dropped
  EXPECT_LT(finalOffset(), 0.01);             // the other three wheels carry the motion
}

TEST_F(Faults, SpikeGivesTwoJumpsAndKeepsTheMotion) {
  Lines f = split(encoders_[300]);
  f[3] = std::to_string((std::stoll(f[3]) + 9000) % 65536);
  encoders_[300] = join(f);
  saveEncoders();
  const Lines g = replayOk();
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].rfind("299,299,jump,3,", 0), 0u) << g[0];
  EXPECT_EQ(g[1].rfind("300,300,jump,3,", 0), 0u) << g[1];
  EXPECT_EQ(poses(), encoders_.size() - 1);
  EXPECT_LT(finalOffset(), 0.005);
  // Without --robust the same two jumps are reported (and kept in odometry.tum).
  size_t jumps = 0;
  for (const std::string& row : replayOk("")) jumps += row.find(",jump,3,") != std::string::npos;
  EXPECT_EQ(jumps, 2u);
}

TEST_F(Faults, CounterOffsetByTheWrapModulusIsTransparent) {
  // A wrong counter width (wheel 1 reported 2^16 higher from row 100 on): increments are
  // taken modulo 2^encoder_bits, so the odometry is exactly the clean one.
  for (size_t k = 100; k < encoders_.size(); ++k) {
    Lines f = split(encoders_[k]);
    f[1] = std::to_string(std::stoll(f[1]) + 65536);
    encoders_[k] = join(f);
  }
  saveEncoders();
  EXPECT_TRUE(replayOk().empty());
  EXPECT_LT(finalOffset(), 1e-12);
}

TEST_F(Faults, CounterResetIsOneJump) {
  // Wheel 4's counter restarts from 0 at row 400 (power glitch): one jump, then decoding
  // continues from the new value.
  const long long at = std::stoll(split(encoders_[400])[4]);
  for (size_t k = 400; k < encoders_.size(); ++k) {
    Lines f = split(encoders_[k]);
    f[4] = std::to_string(((std::stoll(f[4]) - at + 20000) % 65536 + 65536) % 65536);
    encoders_[k] = join(f);
  }
  saveEncoders();
  const Lines g = replayOk();
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].rfind("399,399,jump,4,", 0), 0u) << g[0];
  EXPECT_LT(finalOffset(), 0.005);
}

TEST_F(Faults, DuplicatedRowIsAnErrorOrAReportedDrop) {
  encoders_.insert(encoders_.begin() + 151, encoders_[150]);
  saveEncoders();
  expectError(replay(), (in() / "encoders.csv").string() + ":152: t: time does not increase");
  const Lines g = replayOk("--robust --lenient-time");
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].rfind("150,150,time_repeat,0,", 0), 0u) << g[0];
  EXPECT_EQ(poses(), encoders_.size() - 2);  // every sample but the duplicate
  EXPECT_LT(finalOffset(), 1e-9);
}

TEST_F(Faults, BackwardsTimeIsAnErrorOrAReportedDrop) {
  Lines f = split(encoders_[250]);
  f[0] = split(encoders_[240])[0];
  encoders_[250] = join(f);
  saveEncoders();
  expectError(replay(), (in() / "encoders.csv").string() + ":251: t: time does not increase");
  const Lines g = replayOk("--robust --lenient-time");
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].rfind("249,249,time_backwards,0,", 0), 0u) << g[0];
  EXPECT_EQ(poses(), encoders_.size() - 2);
  // The dropped sample's counts are not lost: the next increment spans both (one arc for
  // two samples: differs from the clean run by rounding of the arc split only).
  EXPECT_LT(finalOffset(), 1e-6);
}

TEST_F(Faults, NonFiniteInAnyEncoderFieldIsAnError) {
  const Lines names = {"t", "enc1", "enc2", "enc3", "enc4"};
  const Lines tokens = {"nan", "inf", "-inf", "1e999", "NaN"};  // one per field (each run costs a process)
  for (size_t col = 0; col < names.size(); ++col) {
    Lines e = encoders_;
    Lines f = split(e[77]);
    f[col] = tokens[col];
    e[77] = join(f);
    writeLines(in() / "encoders.csv", e);
    expectError(replay(), (in() / "encoders.csv").string() + ":78: " + names[col] + ": ");
  }
}

TEST_F(Faults, NonFiniteInPlatformOrGroundTruthIsAnError) {
  const Lines platform = readLines(in() / "platform.yaml");
  const Lines keys = {"wheel_radius", "half_base", "gear_ratio", "encoder_counts_per_rev", "encoder_bits"};
  const Lines tokens = {".nan", ".inf", "-.inf", ".NaN", ".Inf"};
  for (size_t i = 0; i < keys.size(); ++i) {
    const std::string& key = keys[i];
    {
      const std::string& token = tokens[i];
      Lines p = platform;
      bool found = false;
      for (std::string& l : p)
        if (l.rfind(key + ":", 0) == 0) {
          l = key + ": " + token;
          found = true;
        }
      ASSERT_TRUE(found) << key;
      writeLines(in() / "platform.yaml", p);
      expectError(replay(), (in() / "platform.yaml").string() + ": " + key + ": ");
    }
  }
  writeLines(in() / "platform.yaml", platform);
  const Lines gt = readLines(in() / "groundtruth.tum");
  const Lines names = {"t", "x", "y", "z", "qx", "qy", "qz", "qw"};
  for (size_t col = 0; col < names.size(); ++col) {
    Lines g = gt;
    std::stringstream ss(g[20]);
    Lines f;
    for (std::string x; ss >> x;) f.push_back(x);
    ASSERT_EQ(f.size(), 8u);
    f[col] = "nan";
    std::string line;
    for (const std::string& x : f) line += x + " ";
    g[20] = line;
    writeLines(in() / "groundtruth.tum", g);
    expectError(replay(), (in() / "groundtruth.tum").string() + ":21: " + names[col] + ": not finite");
  }
}

TEST_F(Faults, EmptyFilesAreErrorsNamingThem) {
  for (const std::string name : {"encoders.csv", "platform.yaml", "groundtruth.tum", "frames.csv"}) {
    const fs::path p = in() / name;
    const std::string keep = p.string() + ".keep";
    fs::rename(p, keep);
    std::ofstream{p};
    expectError(replay(), p.string());
    fs::rename(keep, p);
  }
  // An empty calib.yaml given with --calib.
  std::ofstream{dir_.path() / "calib.yaml"};
  expectError(replay("--calib " + (dir_.path() / "calib.yaml").string()), (dir_.path() / "calib.yaml").string());
}

TEST_F(Faults, TruncatedEncoderFileIsAnErrorAtItsLastLine) {
  // Cut inside the last row, after its second comma (a log killed mid-write).
  std::string last = encoders_.back();
  last = last.substr(0, last.find(',', last.find(',') + 1) + 1);
  encoders_.back() = last;
  saveEncoders();
  expectError(replay(), (in() / "encoders.csv").string() + ":" + std::to_string(encoders_.size()) + ": ");
}

TEST_F(Faults, OneSampleRecordingGivesOnePose) {
  writeLines(in() / "encoders.csv", {encoders_[0], encoders_[1]});
  const Lines gt = readLines(in() / "groundtruth.tum");
  writeLines(in() / "groundtruth.tum", {gt[0], gt[1]});
  // One pose cannot be scored against the ground truth: a failure naming both files (exit 3) ...
  const CmdResult r = replay();
  EXPECT_EQ(r.status, 3) << r.output;
  EXPECT_NE(r.output.find("groundtruth.tum: " + (out() / "odometry.tum").string() + " not scored"), std::string::npos)
      << r.output;
  // ... that --allow-fallback accepts.
  EXPECT_TRUE(replayOk("--robust --allow-fallback").empty());
  EXPECT_EQ(poses(), 1u);
  // Calibration from it has nothing to fit: a clear error, no calib.yaml.
  const CmdResult c = omniloc("calibrate " + in().string() + " --pose-source groundtruth --out " +
                        (dir_.path() / "calib.yaml").string(), dir_.path() / "log.txt");
  EXPECT_NE(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("omniloc: error: "), std::string::npos) << c.output;
  EXPECT_FALSE(fs::exists(dir_.path() / "calib.yaml"));
}

// `omniloc sim` and `omniloc calibrate` write no NaN/inf either (the replay outputs are scanned
// by every replayOk above). The simulated recording here has no video (binary, not scanned).
TEST_F(Faults, SimAndCalibrateOutputsAreFinite) {
  expectNoNonFinite(in());
  const fs::path calib = out() / "calib.yaml";
  fs::create_directories(out());
  const CmdResult c = omniloc(
      "calibrate " + in().string() + " --pose-source groundtruth --segment 0.25 --out " + calib.string(),
      dir_.path() / "log.txt");
  ASSERT_EQ(c.status, 0) << c.output;
  ASSERT_TRUE(fs::exists(calib));
  expectNoNonFinite(out());
  EXPECT_NE(readLines(calib).size(), 0u);
}

// The ceiling video: a 2 s simulated recording with FFV1 video, tracked by `omniloc track`.
class VideoFaults : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    base_ = new TempDir;
    const fs::path sim = base_->path() / "sim";
    ASSERT_EQ(omniloc("sim --scenario square --seed 3 --duration 2 --out " + sim.string(), base_->path() / "sim.log")
                  .status, 0);
    ASSERT_EQ(omniloc("track " + sim.string() + " --out " + (base_->path() / "clean.tum").string(),
                      base_->path() / "track.log").status, 0);
    clean_ = new data::Trajectory(data::readTum(base_->path() / "clean.tum"));
  }
  static void TearDownTestSuite() {
    delete clean_;
    delete base_;
  }
  void SetUp() override {
    fs::copy(base_->path() / "sim", in());
    frames_ = readLines(in() / "frames.csv");
    ASSERT_GT(frames_.size(), 50u);
    ASSERT_EQ(clean_->size(), frames_.size() - 1);  // a pose on every frame of the clean video
  }
  fs::path in() const { return dir_.path() / "in"; }
  CmdResult track() const {
    return omniloc("track " + in().string() + " --out " + (dir_.path() / "out/camera.tum").string() + " --log " +
                       (dir_.path() / "out/track.csv").string(),
                   dir_.path() / "log.txt");
  }
  void expectError(const CmdResult& r, const std::string& where) const {
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("omniloc: error: " + where), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(dir_.path() / "out/camera.tum"));
  }
  // Exit 2 with the error, but every frame read before the video ended is tracked and written:
  // one track.csv row each, their poses as on the clean video (same times, <= 1 mm), all finite.
  void expectErrorKeepingTrackedFrames(const CmdResult& r, const std::string& where) const {
    EXPECT_EQ(r.status, 2) << r.output;
    EXPECT_NE(r.output.find("omniloc: error: " + where), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("tracked and written"), std::string::npos) << r.output;
    const Lines log = readLines(dir_.path() / "out/track.csv");
    ASSERT_GT(log.size(), 1u);
    const data::Trajectory t = data::readTum(dir_.path() / "out/camera.tum");
    EXPECT_EQ(t.size(), log.size() - 1) << "a pose on every frame read, as on the clean video";
    ASSERT_LE(t.size(), clean_->size());
    for (size_t k = 0; k < t.size(); ++k) {
      EXPECT_EQ(t.t_s[k], clean_->t_s[k]);
      EXPECT_LT(std::hypot(t.T_world_body[k].x - clean_->T_world_body[k].x,
                           t.T_world_body[k].y - clean_->T_world_body[k].y), 1e-3) << "t = " << t.t_s[k];
    }
    expectNoNonFinite(dir_.path() / "out");
  }

  static TempDir* base_;
  static data::Trajectory* clean_;
  TempDir dir_;
  Lines frames_;  // header + one row per frame of the video
};
TempDir* VideoFaults::base_ = nullptr;
data::Trajectory* VideoFaults::clean_ = nullptr;

TEST_F(VideoFaults, CorruptedFramesInTheMiddleGiveNoPoseNotAWrongOne) {
  // Three 4 KiB blocks of random bytes at 40, 50 and 60 % of the file.
  const fs::path video = in() / "video.mkv";
  std::string bytes;
  {
    std::ifstream f(video, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  std::mt19937 rng(1);
  for (int k = 4; k <= 6; ++k)
    for (size_t i = bytes.size() * static_cast<size_t>(k) / 10, e = i + 4096; i < e; ++i)
      bytes[i] = static_cast<char>(rng() & 0xff);
  std::ofstream(video, std::ios::binary) << bytes;
  const CmdResult r = track();
  ASSERT_EQ(r.status, 0) << r.output;
  expectNoNonFinite(dir_.path() / "out");
  // One log row per frame; the corrupted frames say why they have no pose.
  const Lines log = readLines(dir_.path() / "out/track.csv");
  ASSERT_EQ(log.size(), frames_.size());
  size_t no_pose = 0;
  for (const std::string& row : log) no_pose += row.find(",no_pose,") != std::string::npos;
  EXPECT_GT(no_pose, 0u) << "the corruption did not reach any frame";
  const data::Trajectory t = data::readTum(dir_.path() / "out/camera.tum");
  EXPECT_EQ(t.size() + no_pose, frames_.size() - 1);
  // Every pose written is as good as on the clean video (<= 1 mm from the clean track).
  for (size_t k = 0; k < t.size(); ++k) {
    mrpt::math::TPose2D ref;
    ASSERT_TRUE(data::interpolate(*clean_, t.t_s[k], ref));
    EXPECT_LT(std::hypot(t.T_world_body[k].x - ref.x, t.T_world_body[k].y - ref.y), 1e-3) << "t = " << t.t_s[k];
  }
}

TEST_F(VideoFaults, TruncatedVideoKeepsWhatWasTrackedAndFails) {
  const fs::path video = in() / "video.mkv";
  fs::resize_file(video, fs::file_size(video) * 6 / 10);
  const CmdResult r = track();
  expectErrorKeepingTrackedFrames(r, video.string() + ": video ends after ");
  EXPECT_NE(r.output.find("but frames.csv lists " + std::to_string(frames_.size() - 1)), std::string::npos);
  const size_t read = readLines(dir_.path() / "out/track.csv").size() - 1;
  EXPECT_LT(read, frames_.size() - 1);
  EXPECT_GT(read, (frames_.size() - 1) / 3) << "60 % of the file holds more than a third of the frames";
}

// `omniloc replay` on the same cut video: the recording is cut at the last frame read (as after
// Ctrl-C), every stage runs on that part, the files are complete and finite, and it exits 2
// with the error.
TEST_F(VideoFaults, ReplayOfATruncatedVideoKeepsWhatWasProcessedAndFails) {
  const fs::path video = in() / "video.mkv";
  fs::resize_file(video, fs::file_size(video) * 6 / 10);
  const fs::path out = dir_.path() / "replay";
  const CmdResult r = omniloc("replay " + in().string() + " --no-report --out " + out.string(), dir_.path() / "log.txt");
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_NE(r.output.find("omniloc: error: " + video.string() + ": video ends after "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("are complete and cover t <= "), std::string::npos) << r.output;
  const data::Trajectory cam = data::readTum(out / "camera.tum");
  const data::Trajectory odo = data::readTum(out / "odometry.tum");
  ASSERT_GT(cam.size(), (frames_.size() - 1) / 3) << "60 % of the file holds more than a third of the frames";
  EXPECT_LT(cam.size(), clean_->size());
  ASSERT_GT(odo.size(), 10u);
  // Cut at the last frame read plus the clock-offset search range (0.5 s, the offset is estimated from this part).
  EXPECT_LE(odo.t_s.back(), cam.t_s.back() + 0.5 + 1e-3) << "encoders cut near the last tracked frame";
  EXPECT_LT(odo.t_s.back(), data::readTum(in() / "groundtruth.tum").t_s.back() - 0.1) << "the recording was cut";
  expectNoNonFinite(out);
}

TEST_F(VideoFaults, MissingOrExtraFrameRowsAreErrors) {
  Lines f = frames_;
  f.erase(f.begin() + 30);
  writeLines(in() / "frames.csv", f);
  expectError(track(), (in() / "frames.csv").string() + ":" + std::to_string(frames_.size() - 1) + ": frame: video.mkv has more frames");
  // An extra row looks like a video cut after its last frame: every frame is tracked and kept.
  f = frames_;
  const Lines last = split(f.back());
  f.push_back(std::to_string(std::stoll(last[0]) + 1) + "," + std::to_string(std::stod(last[1]) + 0.04));
  writeLines(in() / "frames.csv", f);
  expectErrorKeepingTrackedFrames(track(), (in() / "video.mkv").string() + ": video ends after " +
                                               std::to_string(frames_.size() - 1));
  EXPECT_EQ(readLines(dir_.path() / "out/track.csv").size(), frames_.size());
}

TEST_F(VideoFaults, CameraClockJumpingBackIsAnError) {
  Lines f = frames_;
  Lines row = split(f[30]);
  row[1] = split(f[20])[1];
  f[30] = join(row);
  writeLines(in() / "frames.csv", f);
  expectError(track(), (in() / "frames.csv").string() + ":31: t: time does not increase");
}

TEST_F(VideoFaults, CameraClockJumpingForwardIsReported) {
  // +5 s from row 30 on: poses keep their (jumped) times, and the jump is reported.
  Lines f = frames_;
  for (size_t k = 30; k < f.size(); ++k) {
    Lines row = split(f[k]);
    row[1] = std::to_string(std::stod(row[1]) + 5.0);
    f[k] = join(row);
  }
  writeLines(in() / "frames.csv", f);
  const CmdResult r = track();
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find((in() / "frames.csv").string() + ":31: t: camera clock jumps"), std::string::npos)
      << r.output;
  expectNoNonFinite(dir_.path() / "out");
  EXPECT_EQ(data::readTum(dir_.path() / "out/camera.tum").size(), frames_.size() - 1);
}

TEST_F(VideoFaults, CollinearLedsInThePlatformAreAnError) {
  Lines p = readLines(in() / "platform.yaml");
  Lines out;
  for (size_t k = 0; k < p.size(); ++k) {
    if (p[k].find("data: [") != std::string::npos) {  // led_positions: three points on a line
      out.push_back("   data: [ 0.2, 0.0, 0.0, 0.0, -0.1, 0.0 ]");
      while (p[k].find(']') == std::string::npos) ++k;
      continue;
    }
    out.push_back(p[k]);
  }
  writeLines(in() / "platform.yaml", out);
  expectError(track(), (in() / "platform.yaml").string() + ": led_positions: the three LEDs are (nearly) collinear");
}

// LED detections that are collinear or coincident (reflections, a merged spot) give no pose
// or one with a chi2 far beyond any gate, and never a non-finite one.
TEST(DegenerateGeometry, CollinearOrCoincidentLedDetections) {
  Eigen::Matrix<double, 3, 2> leds;
  leds << 0.22, 0.0, -0.08, 0.14, -0.12, -0.12;
  const Eigen::Matrix2d cov = Eigen::Matrix2d::Identity() * 1e-8;  // 0.1 mm
  for (const std::vector<Eigen::Vector2d>& q :
       {std::vector<Eigen::Vector2d>{{0.3, 0.0}, {0.4, 0.0}, {0.5, 0.0}},
        std::vector<Eigen::Vector2d>{{0.3, 0.1}, {0.3, 0.1}, {0.3, 0.1}},
        std::vector<Eigen::Vector2d>{{0.3, 0.1}, {0.3, 0.1}}}) {
    std::vector<vision::LedObservation> obs;
    for (size_t i = 0; i < q.size(); ++i) obs.push_back({static_cast<int>(i), q[i], cov});
    const std::optional<vision::PoseFit> fit = vision::fitPose(leds, obs);
    if (!fit) continue;
    EXPECT_TRUE(std::isfinite(fit->T_world_body.x) && std::isfinite(fit->T_world_body.y) &&
                std::isfinite(fit->T_world_body.phi) && std::isfinite(fit->chi2));
    EXPECT_GT(fit->chi2, 1e3) << "a degenerate detection set fits the LED triangle";
  }
}

}  // namespace
}  // namespace omniloc::test
