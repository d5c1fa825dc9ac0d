#include "targets.h"

#include <omniloc/data/calibration.h>
#include <omniloc/data/camera.h>
#include <omniloc/data/encoders.h>
#include <omniloc/data/error.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/live/sources.h>
#include <omniloc/odometry/odometry.h>
#include <omniloc/sim/simulator.h>
#include <omniloc/vision/camera_calib.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <iterator>
#include <random>
#include <string>

#include <Eigen/Core>
#include <spdlog/spdlog.h>
#include <unistd.h>

namespace omniloc::fuzz {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void bug(const fs::path& file, const std::string& what) {
  std::fprintf(stderr, "FUZZ BUG on %s: %s\n", file.c_str(), what.c_str());
  std::fflush(stderr);
  std::abort();
}

void require(bool ok, const fs::path& file, const char* what) {
  if (!ok) bug(file, what);
}

bool finite(double v) { return std::isfinite(v); }

void checkIncreasing(const std::vector<double>& t, const fs::path& file, const char* what) {
  for (size_t k = 0; k < t.size(); ++k) {
    require(finite(t[k]), file, what);
    if (k > 0) require(t[k] > t[k - 1], file, what);
  }
}

// Odometry on a parsed 4-wheel log: every decoded value and every pose finite, every
// dropped sample reported (nothing lost silently).
void checkOdometry(const data::EncoderLog& log, const fs::path& file) {
  if (log.wheel_count != 4) return;
  for (int bits : {16, 0}) {
    data::Platform p;
    p.wheel_radius_m = 0.1;
    p.half_base_m = 0.25;
    p.encoder_counts_per_rev = 2048;
    p.encoder_bits = bits;
    for (bool robust : {false, true}) {
      odometry::OdometryOptions o;
      o.decode.report_only = !robust;
      o.exclude_slipping_wheel = robust;
      const odometry::OdometryResult r = odometry::robustOdometry(p, log, o);
      const odometry::DecodedEncoders& d = r.decoded;
      checkIncreasing(d.t_s, file, "decoded t not finite or not increasing");
      require(d.dtheta.allFinite(), file, "decoded wheel increment not finite");
      size_t time_glitches = 0;
      for (const odometry::Glitch& g : d.glitches)
        time_glitches += g.kind == odometry::GlitchKind::kTimeRepeat || g.kind == odometry::GlitchKind::kTimeBackwards;
      require(d.size() + time_glitches == log.size(), file, "a dropped encoder sample is not reported");
      require(r.trajectory.size() == d.size(), file, "odometry pose count differs from decoded samples");
      for (const auto& pose : r.trajectory.T_world_body)
        require(finite(pose.x) && finite(pose.y) && finite(pose.phi), file, "odometry pose not finite");
      for (const Eigen::Matrix3d& P : r.covariance) require(P.allFinite(), file, "odometry covariance not finite");
      for (const odometry::SlipInterval& s : r.slips)
        require(finite(s.t_start_s) && finite(s.t_end_s) && finite(s.peak_rad) && finite(s.confidence), file,
                "slip interval not finite");
    }
  }
}

Outcome encoders(const fs::path& file, bool lenient) {
  const data::EncoderLog log = data::readEncoders(file, data::EncoderReadOptions{lenient});
  require(log.wheel_count >= 3, file, "fewer than 3 wheels accepted");
  require(log.size() > 0, file, "empty log accepted");
  require(log.ticks.size() == log.size() * static_cast<size_t>(log.wheel_count), file, "ticks size");
  if (lenient) {
    for (double t : log.t_encoder_s) require(finite(t), file, "t not finite");
  } else {
    checkIncreasing(log.t_encoder_s, file, "t not finite or not increasing");
  }
  checkOdometry(log, file);
  return Outcome::kParsed;
}

Outcome encodersBoth(const fs::path& file) {
  Outcome strict = Outcome::kRejected;
  try {
    strict = encoders(file, false);
  } catch (const data::InputError&) {
    // A strict rejection may still be a lenient parse (time not increasing).
    strict = Outcome::kRejected;
  }
  const Outcome lenient = encoders(file, true);  // InputError propagates to runOne's check
  (void)strict;
  return lenient;
}

Outcome frames(const fs::path& file) {
  const data::FrameLog f = data::readFrames(file);
  require(f.size() > 0 && f.t_camera_s.size() == f.frame.size(), file, "frame log sizes");
  checkIncreasing(f.t_camera_s, file, "frame t not finite or not increasing");
  for (size_t k = 0; k < f.size(); ++k) {
    require(f.frame[k] >= 0, file, "negative frame index");
    if (k > 0) require(f.frame[k] > f.frame[k - 1], file, "frame index not increasing");
  }
  return Outcome::kParsed;
}

// TUM headings come from a quaternion (in [-pi, pi]); OptiOdom's theta is taken as recorded.
void checkTrajectory(const data::Trajectory& t, const fs::path& file, bool wrapped_heading) {
  require(t.t_s.size() == t.T_world_body.size(), file, "trajectory sizes");
  checkIncreasing(t.t_s, file, "pose t not finite or not increasing");
  for (const auto& p : t.T_world_body) {
    require(finite(p.x) && finite(p.y) && finite(p.phi), file, "pose not finite");
    if (wrapped_heading) require(std::abs(p.phi) <= M_PI + 1e-12, file, "heading outside [-pi, pi]");
  }
}

Outcome tum(const fs::path& file) {
  checkTrajectory(data::readTum(file), file, true);
  return Outcome::kParsed;
}

// A platform that omniloc accepts must give finite, full-rank kinematics.
void checkPlatform(const data::Platform& p, const fs::path& file) {
  require(finite(p.wheel_radius_m) && p.wheel_radius_m > 0, file, "wheel_radius");
  require(finite(p.half_base_m) && p.half_base_m > 0, file, "half_base");
  const double q = p.radPerCount();
  require(finite(q) && q > 0, file, "radians per count not finite and positive");
  require(p.encoder_bits >= 0 && p.encoder_bits <= 62, file, "encoder_bits");
  const std::vector<data::WheelGeometry> wheels = p.layout();
  require(wheels.size() >= 3 && wheels.size() <= 32, file, "wheel count outside [3, 32]");
  const Eigen::MatrixX3d J = data::wheelJacobian(wheels);
  require(J.allFinite(), file, "wheel Jacobian not finite");
  const Eigen::Matrix3d JtJ = J.transpose() * J;
  require(JtJ.allFinite(), file, "J^T J not finite");
  if (p.led_positions_body_m) {
    require(p.led_positions_body_m->allFinite() && finite(p.led_height_m), file, "LEDs not finite");
  }
}

Outcome platform(const fs::path& file) {
  const data::Platform p = data::readPlatform(file);
  checkPlatform(p, file);
  // What omniloc writes, it reads back.
  const fs::path copy = file.parent_path() / "copy-platform.yaml";
  data::writePlatform(p, copy);
  checkPlatform(data::readPlatform(copy), copy);
  return Outcome::kParsed;
}

Outcome camera(const fs::path& file) {
  const data::CameraModel c = data::readCamera(file);
  require(c.image_width > 0 && c.image_height > 0, file, "image size");
  require(c.camera_matrix.allFinite() && c.distortion.allFinite() && c.T_camera_world.matrix().allFinite(), file,
          "camera model not finite");
  const fs::path copy = file.parent_path() / "copy-camera.yaml";
  data::writeCamera(c, copy);
  (void)data::readCamera(copy);
  return Outcome::kParsed;
}

Outcome calibration(const fs::path& file) {
  const data::Calibration c = data::readCalibration(file);
  require(c.wheel_radii_m.size() >= 3, file, "fewer than 3 radii");
  for (double r : c.wheel_radii_m) require(finite(r) && r > 0, file, "radius");
  for (double s : c.wheel_radii_sigma_m) require(finite(s) && s >= 0, file, "radius sigma");
  require(finite(c.half_base_m) && c.half_base_m > 0, file, "half_base");
  for (const std::optional<double>& v :
       {c.half_base_sigma_m, c.roller_angle_scale, c.roller_angle_scale_sigma, c.camera_time_offset_s,
        c.camera_time_offset_sigma_s})
    if (v) require(finite(*v), file, "optional value not finite");
  for (const std::optional<double>& s : {c.half_base_sigma_m, c.roller_angle_scale_sigma, c.camera_time_offset_sigma_s})
    if (s) require(*s >= 0, file, "negative sigma accepted");
  // Applied to the paper's platform (when the wheel count fits), the kinematics stay finite.
  if (c.wheel_radii_m.size() == 4) {
    data::Platform p;
    p.wheel_radius_m = 0.1;
    p.half_base_m = 0.25;
    p.encoder_counts_per_rev = 2048;
    p.encoder_bits = 16;
    try {
      checkPlatform(data::applyCalibration(p, c, file.string()), file);
    } catch (const data::InputError& e) {
      require(e.file() == file.string(), file, "applyCalibration error names another file");
    }
  }
  return Outcome::kParsed;
}

Outcome optiodomRun(const fs::path& file) {
  const data::OptiOdomRun run = data::readOptiOdomRun(file, 4);
  require(run.encoders.wheel_count == 4 && run.encoders.ticks.size() == 4 * run.encoders.size(), file, "run sizes");
  checkIncreasing(run.encoders.t_encoder_s, file, "run t not finite or not increasing");
  checkTrajectory(run.groundtruth, file, false);
  checkOdometry(run.encoders, file);
  return Outcome::kParsed;
}

Outcome optiodomMeta(const fs::path& file) {
  const data::OptiOdomMetadata meta = data::readOptiOdomMetadata(file);
  require(meta.L_m.size() >= 2 && meta.D_m.size() >= 4, file, "metadata sizes");
  const data::Platform p = data::optiOdomPlatform(meta);
  checkPlatform(p, file);
  return Outcome::kParsed;
}

// The live encoder protocol: live::EncoderLineParser on each line of the input, cut at '\n'
// as the serial and UDP sources do (a last line without '\n' included, as the file source
// reads it), for a 4-wheel platform with 3 malformed lines in a row fatal.
Outcome liveEncoderLines(const fs::path& file) {
  spdlog::set_level(spdlog::level::off);  // one warning per skipped line otherwise
  std::ifstream in(file, std::ios::binary);
  const std::string bytes{std::istreambuf_iterator<char>(in), {}};
  live::EncoderLineParser parser(file.string(), 4, 3);
  size_t fed = 0, samples = 0;
  double last_t = 0;
  try {
    for (size_t start = 0; start < bytes.size();) {
      const size_t end = std::min(bytes.find('\n', start), bytes.size());
      const std::optional<live::EncoderSample> s = parser.parse(std::string_view(bytes).substr(start, end - start));
      ++fed;
      start = end + 1;
      if (!s) continue;
      require(s->ticks.size() == 4, file, "sample without 4 counters");
      require(finite(s->t_encoder_s), file, "sample t not finite");
      if (samples++ > 0) require(s->t_encoder_s > last_t, file, "sample t does not increase");
      last_t = s->t_encoder_s;
    }
  } catch (const data::InputError& e) {
    require(e.line() == static_cast<int>(fed + 1), file, "InputError names another line than the one parsed");
    throw;
  }
  require(parser.lines() == fed, file, "parser line count differs from the lines fed");
  require(samples + parser.malformed() <= fed, file, "more samples and malformed lines than lines");
  return Outcome::kParsed;
}

Outcome floorPoints(const fs::path& file) {
  const std::vector<vision::FloorPoint> points = vision::readFloorPoints(file);
  require(points.size() >= 4, file, "fewer than 4 floor points accepted");
  for (const vision::FloorPoint& p : points)
    require(p.p_world.allFinite() && p.px.allFinite(), file, "floor point not finite");
  return Outcome::kParsed;
}

// A --config file applied to a scenario: every value that it can set stays finite and within
// the documented ranges and cross-checks.
Outcome simConfig(const fs::path& file) {
  static const sim::ScenarioConfig kBase = sim::makeScenario("square", 1);
  sim::ScenarioConfig c = kBase;
  sim::applyConfigFile(c, file);
  const sim::PlantParams& p = c.plant;
  require(finite(p.friction.mu_static) && finite(p.friction.mu_kinetic) && p.friction.mu_kinetic >= 0 &&
              p.friction.mu_kinetic <= p.friction.mu_static,
          file, "friction");
  for (const auto& w : p.wheels)
    require(w.radius_m > 0 && finite(w.radius_m) && finite(w.toe_rad) && finite(w.ripple) && finite(w.floor_height_m) &&
                w.spring_N_per_m > 0 && finite(w.spring_N_per_m),
            file, "wheel parameters");
  require(finite(p.half_base_m) && p.half_base_m > 0, file, "half_base");
  require(p.chassis.arm_com_body_m.allFinite() && finite(p.chassis.arm_mass_kg) &&
              finite(p.chassis.arm_com_height_m),
          file, "arm");
  require(c.physics_substeps >= 1 && c.physics_substeps <= 100, file, "physics_substeps");
  require(c.encoders.rate_hz > 0 && c.encoders.jitter_s >= 0 && 2 * c.encoders.jitter_s * c.encoders.rate_hz < 1, file,
          "encoder rate and jitter");
  require(c.camera.fps > 0 && finite(c.camera.fps) && finite(c.camera.time_offset_s), file, "camera");
  for (size_t k = 0; k < c.arm_moves.size(); ++k) {
    const sim::ArmMove& m = c.arm_moves[k];
    require(m.t_start_s >= 0 && m.t_end_s >= m.t_start_s && m.arm_com_body_m.allFinite(), file, "arm move");
    if (k > 0) require(m.t_start_s >= c.arm_moves[k - 1].t_end_s, file, "arm moves overlap");
  }
  for (const auto& o : c.camera.occlusions)
    require(o.t_end_s > o.t_start_s && o.index >= 1 && o.index <= 3, file, "occlusion");
  return Outcome::kParsed;
}

const std::vector<Target> kTargets = {
    {"encoders", "encoders.csv", encodersBoth},
    {"frames", "frames.csv", frames},
    {"tum", "groundtruth.tum", tum},
    {"platform", "platform.yaml", platform},
    {"camera", "camera.yaml", camera},
    {"calib", "calib.yaml", calibration},
    {"optiodom_run", "run-01.csv", optiodomRun},
    {"optiodom_meta", "metadata.csv", optiodomMeta},
    {"live_line", "encoders.txt", liveEncoderLines},
    {"floor_points", "floor_points.csv", floorPoints},
    {"sim_config", "sim.cfg", simConfig},
};

}  // namespace

const std::vector<Target>& targets() { return kTargets; }

const Target* findTarget(std::string_view name) {
  for (const Target& t : kTargets)
    if (name == t.name) return &t;
  return nullptr;
}

Outcome runOne(const Target& target, const fs::path& scratch, const uint8_t* data, size_t size) {
  const fs::path file = scratch / target.file_name;
  {
    std::FILE* f = std::fopen(file.c_str(), "wb");
    if (!f) bug(file, "cannot write the scratch file");
    if (size > 0 && std::fwrite(data, 1, size, f) != size) bug(file, "short write");
    std::fclose(f);
  }
  try {
    return target.run(file);
  } catch (const data::InputError& e) {
    // The documented rejection: names this file (or the copy written back), says why.
    const std::string what = e.what();
    if (e.file().empty() || what.rfind(e.file(), 0) != 0 || e.reason().empty() || e.line() < 0)
      bug(file, "malformed InputError: " + what);
    if (e.file() != file.string() && e.file().find("copy-") == std::string::npos)
      bug(file, "InputError names another file: " + what);
    if (e.file().find("copy-") != std::string::npos) bug(file, "omniloc cannot read back what it wrote: " + what);
    return Outcome::kRejected;
  } catch (const std::exception& e) {
    bug(file, std::string("exception other than data::InputError: ") + e.what());
  } catch (...) {
    bug(file, "non-standard exception");
  }
}

fs::path makeScratchDir(std::string_view tag) {
  std::error_code ec;
  fs::path base = "/dev/shm";
  if (!fs::is_directory(base, ec) || access(base.c_str(), W_OK) != 0) base = fs::temp_directory_path();
  const fs::path dir =
      base / ("omniloc-fuzz-" + std::string(tag) + "-" + std::to_string(getpid()) + "-" +
              std::to_string(std::random_device{}()));
  fs::create_directories(dir);
  return dir;
}

}  // namespace omniloc::fuzz
