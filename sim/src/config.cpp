// --config FILE: `key: value` lines, '#' starts a comment; values are numbers or
// comma-separated lists of numbers, or one word of a key's list (video_codec). Every key is
// checked for count and range.
#include <omniloc/data/error.h>
#include <omniloc/sim/simulator.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace omniloc::sim {
namespace {

std::string trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

struct Key {
  size_t count;          // number of values
  double lo, hi;         // closed range of each value
  const char* help;
  std::function<void(ScenarioConfig&, const std::vector<double>&)> apply;
  std::vector<std::string> words = {};  // non-empty: the value is one of these, passed as its index
};

constexpr double kInf = std::numeric_limits<double>::infinity();

const std::map<std::string, Key>& keys() {
  static const std::map<std::string, Key> k = {
      {"mu_static", {1, 0.0, 5.0, "static friction coefficient", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.friction.mu_static = v[0]; }}},
      {"mu_kinetic", {1, 0.0, 5.0, "sliding friction coefficient (<= mu_static)", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.friction.mu_kinetic = v[0]; }}},
      {"wheel_radii", {4, 0.01, 1.0, "TRUE radius of wheels 1..4 [m]", [](ScenarioConfig& c, const std::vector<double>& v) { for (size_t i = 0; i < kWheels; ++i) c.plant.wheels[i].radius_m = v[i]; }}},
      {"toe", {4, -0.1, 0.1, "drive axis misalignment of wheels 1..4 [rad]", [](ScenarioConfig& c, const std::vector<double>& v) { for (size_t i = 0; i < kWheels; ++i) c.plant.wheels[i].toe_rad = v[i]; }}},
      {"half_base", {1, 0.01, 2.0, "TRUE half base L [m]", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.half_base_m = v[0]; }}},
      {"ripple", {1, 0.0, 0.05, "relative roller ripple of the rolling radius", [](ScenarioConfig& c, const std::vector<double>& v) { for (auto& w : c.plant.wheels) w.ripple = v[0]; }}},
      {"arm_mass", {1, 0.0, 500.0, "arm mass [kg]", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.chassis.arm_mass_kg = v[0]; }}},
      {"arm_com", {2, -1.0, 1.0, "arm centre of mass x, y in the body frame [m]", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.chassis.arm_com_body_m = Eigen::Vector2d(v[0], v[1]); }}},
      {"arm_move", {4, -100.0, 1e6, "t_start, t_end [s], arm COM x, y [m]: arm moves (repeatable, in order)", [](ScenarioConfig& c, const std::vector<double>& v) { c.arm_moves.push_back({v[0], v[1], Eigen::Vector2d(v[2], v[3])}); }}},
      {"arm_com_height", {1, 0.0, 3.0, "arm centre of mass height [m]", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.chassis.arm_com_height_m = v[0]; }}},
      {"floor_heights", {4, -0.05, 0.05, "floor height under wheels 1..4 [m]", [](ScenarioConfig& c, const std::vector<double>& v) { for (size_t i = 0; i < kWheels; ++i) c.plant.wheels[i].floor_height_m = v[i]; }}},
      {"spring_stiffness", {4, 1.0, 1e8, "suspension spring of wheels 1..4 [N/m]", [](ScenarioConfig& c, const std::vector<double>& v) { for (size_t i = 0; i < kWheels; ++i) c.plant.wheels[i].spring_N_per_m = v[i]; }}},
      {"roller_damping", {1, 0.0, 1e4, "free-roller drag [N s/m]", [](ScenarioConfig& c, const std::vector<double>& v) { c.plant.friction.roller_damping_Ns_per_m = v[0]; }}},
      {"torque_limit", {1, 1e-3, 100.0, "motor torque limit [N m]", [](ScenarioConfig& c, const std::vector<double>& v) { for (auto& m : c.plant.motors) m.torque_limit_Nm = v[0]; }}},
      {"servo_kp", {1, 0.0, 1e4, "Eq. (4) k_p [N m/rad]", [](ScenarioConfig& c, const std::vector<double>& v) { c.servo.kp_Nm_per_rad = v[0]; }}},
      {"servo_kv", {1, 0.0, 1e4, "Eq. (4) k_v [N m s/rad]", [](ScenarioConfig& c, const std::vector<double>& v) { c.servo.kv_Nms_per_rad = v[0]; }}},
      {"servo_ki", {1, 0.0, 1e5, "Eq. (4) k_i [N m/(rad s)]", [](ScenarioConfig& c, const std::vector<double>& v) { c.servo.ki_Nm_per_rad_s = v[0]; }}},
      {"ideal_servos", {1, 0.0, 1.0, "1: wheels follow their targets exactly", [](ScenarioConfig& c, const std::vector<double>& v) { c.servo.ideal = v[0] != 0; }}},
      {"physics_substeps", {1, 1.0, 100.0, "plant integration steps per 1 ms servo period (diagnostic)", [](ScenarioConfig& c, const std::vector<double>& v) { c.physics_substeps = static_cast<int>(v[0]); }}},
      {"true_geometry_targets", {1, 0.0, 1.0, "1: wheel targets through the TRUE Jacobian (diagnostics)", [](ScenarioConfig& c, const std::vector<double>& v) { c.servo.true_geometry_targets = v[0] != 0; }}},
      {"powered_wheels", {4, 0.0, 1.0, "1/0 per wheel: position-controlled or free-rolling", [](ScenarioConfig& c, const std::vector<double>& v) { for (size_t i = 0; i < kWheels; ++i) c.servo.powered[i] = v[i] != 0; }}},
      {"encoder_rate", {1, 1.0, 1000.0, "encoder logging rate [Hz]", [](ScenarioConfig& c, const std::vector<double>& v) { c.encoders.rate_hz = v[0]; }}},
      {"encoder_jitter", {1, 0.0, 0.01, "encoder timestamp jitter, uniform +- [s]", [](ScenarioConfig& c, const std::vector<double>& v) { c.encoders.jitter_s = v[0]; }}},
      {"encoder_random_start", {1, 0.0, 1.0, "1: counters start at a random value", [](ScenarioConfig& c, const std::vector<double>& v) { c.encoders.random_start = v[0] != 0; }}},
      {"camera_time_offset", {1, -10.0, 10.0, "t_encoder - t_camera [s]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.time_offset_s = v[0]; }}},
      {"camera_fps", {1, 1.0, 240.0, "frame rate [Hz]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.fps = v[0]; }}},
      {"camera_noise", {1, 0.0, 50.0, "sensor noise sigma [DN]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.noise_sigma = v[0]; }}},
      {"random_occlusion", {1, 0.0, 1.0, "1: one seeded 0.6 s occlusion of a random LED", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.random_occlusion = v[0] != 0; }}},
      {"drop_probability", {1, 0.0, 0.5, "probability that a frame is dropped", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.drop_probability = v[0]; }}},
      {"camera_exposure", {1, 1e-4, 0.1, "exposure time (motion blur) [s]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.exposure_s = v[0]; }}},
      {"led_peak", {1, 1.0, 1e4, "LED spot peak at gain 1 [DN, 8-bit scale; > 255 saturates]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.led_peak_dn = v[0]; }}},
      {"spot_sigma", {1, 0.3, 10.0, "LED spot sigma before motion blur [px]", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.spot_sigma_px = v[0]; }}},
      {"blooming", {1, 0.0, 1.0, "1: charge above the full well (255 DN) spills along the column", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.blooming = v[0] != 0; }}},
      {"vignetting", {1, 0.0, 1.0, "a of the gain 1 - a (1 - cos^4 field angle); 0 off, 1 cos^4", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.vignetting = v[0]; }}},
      {"camera_gain", {1, 0.01, 100.0, "amplifier gain (before noise)", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.gain = v[0]; }}},
      {"bit_depth", {1, 8.0, 16.0, "8 or 16: frame depth (16: in-memory frames only: no video, no mjpg)", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.bit_depth = static_cast<int>(v[0]); }}},
      {"video_codec", {1, 0.0, 1.0, "ffv1: frames as rendered; mjpg: through JPEG at mjpg_quality as a USB camera sends them", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.codec = v[0] == 0 ? VideoCodec::kFfv1 : VideoCodec::kMjpg; }, {"ffv1", "mjpg"}}},
      {"mjpg_quality", {1, 1.0, 100.0, "JPEG quality of video_codec mjpg", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.mjpg_quality = static_cast<int>(v[0]); }}},
      {"apriltag", {2, 0.0, 586.0, "tag edge (black border, outer) [m], tag36h11 id: track an AprilTag at the body origin instead of the LEDs", [](ScenarioConfig& c, const std::vector<double>& v) {
         c.nominal.marker = data::MarkerKind::kAprilTag;
         data::AprilTagMarker tag;
         tag.size_m = v[0];
         tag.id = static_cast<int>(v[1]);
         c.nominal.apriltag = tag;
       }}},
      {"occlusion", {3, 0.0, kInf, "t_start, t_end [s], LED 1..3 (repeatable)", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.occlusions.push_back({v[0], v[1], static_cast<int>(v[2])}); }}},
      {"rolling_shutter_readout", {1, 0.0, 0.5, "first-to-last row readout [s]; 0 = global shutter (camera.yaml)", [](ScenarioConfig& c, const std::vector<double>& v) { c.camera.rolling_shutter_readout_s = v[0]; }}},
  };
  return k;
}

}  // namespace

std::string configKeysHelp() {
  std::string s;
  size_t width = 0;
  for (const auto& entry : keys()) width = std::max(width, entry.first.size());
  for (const auto& [name, key] : keys()) s += fmt::format("  {:<{}} {}\n", name, width, key.help);
  return s;
}

void applyConfigFile(ScenarioConfig& config, const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path);
  if (!in) throw data::InputError(file, 0, "", "cannot open file");
  std::string raw;
  int line_no = 0, mu_line = 0, jitter_line = 0, bit_depth_line = 0;
  while (std::getline(in, raw)) {
    ++line_no;
    const std::string line = trim(raw.substr(0, raw.find('#')));
    if (line.empty()) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) throw data::InputError(file, line_no, "", fmt::format("expected \"key: value\", got \"{}\"", line));
    const std::string name = trim(line.substr(0, colon));
    const auto it = keys().find(name);
    if (it == keys().end()) throw data::InputError(file, line_no, name, "unknown key (omniloc sim --help lists the keys)");
    const Key& key = it->second;
    std::vector<double> values;
    const std::string text = line.substr(colon + 1);
    size_t pos = 0;
    if (!key.words.empty()) {
      const std::string word = trim(text);
      const auto w = std::find(key.words.begin(), key.words.end(), word);
      if (w == key.words.end())
        throw data::InputError(file, line_no, name, fmt::format("expected one of {}, got \"{}\"", fmt::join(key.words, ", "), word));
      values.push_back(static_cast<double>(w - key.words.begin()));
      pos = text.size() + 1;
    }
    while (pos <= text.size()) {
      const size_t comma = std::min(text.find(',', pos), text.size());
      const std::string item = trim(text.substr(pos, comma - pos));
      double v = 0;
      const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
      if (item.empty() || ec != std::errc() || end != item.data() + item.size() || !std::isfinite(v))
        throw data::InputError(file, line_no, name, fmt::format("not a number: \"{}\"", item));
      if (v < key.lo || v > key.hi)
        throw data::InputError(file, line_no, name, fmt::format("{} outside [{}, {}]", v, key.lo, key.hi));
      values.push_back(v);
      pos = comma + 1;
    }
    if (values.size() != key.count)
      throw data::InputError(file, line_no, name, fmt::format("expected {} value(s), got {}", key.count, values.size()));
    if (name == "arm_move") {
      if (values[0] < 0 || !(values[1] >= values[0])) throw data::InputError(file, line_no, name, "needs 0 <= t_start <= t_end");
      if (std::abs(values[2]) > 1 || std::abs(values[3]) > 1) throw data::InputError(file, line_no, name, "arm COM outside [-1, 1] m");
      if (!config.arm_moves.empty() && values[0] < config.arm_moves.back().t_end_s)
        throw data::InputError(file, line_no, name, "starts before the previous arm move ends");
    }
    if (name == "occlusion") {
      if (!(values[1] > values[0])) throw data::InputError(file, line_no, name, "t_end must exceed t_start");
      if (values[2] != 1 && values[2] != 2 && values[2] != 3) throw data::InputError(file, line_no, name, "LED must be 1, 2 or 3");
    }
    if (name == "apriltag") {
      if (!(values[0] >= 0.02 && values[0] <= 1.0)) throw data::InputError(file, line_no, name, fmt::format("tag edge {} m outside [0.02, 1]", values[0]));
      if (values[1] != std::floor(values[1])) throw data::InputError(file, line_no, name, fmt::format("tag id must be an integer, got {}", values[1]));
    }
    if ((name == "physics_substeps" || name == "mjpg_quality") && values[0] != std::floor(values[0]))
      throw data::InputError(file, line_no, name, fmt::format("expected an integer, got {}", values[0]));
    if (name == "encoder_rate" && std::abs(1000.0 / values[0] - std::round(1000.0 / values[0])) > 1e-9)
      throw data::InputError(file, line_no, name, fmt::format("{} Hz does not divide the 1 kHz physics rate", values[0]));
    if (name == "bit_depth" && values[0] != 8 && values[0] != 16)
      throw data::InputError(file, line_no, name, fmt::format("expected 8 or 16, got {}", values[0]));
    for (const char* flag : {"blooming", "ideal_servos", "true_geometry_targets", "random_occlusion", "powered_wheels", "encoder_random_start"})
      if (name == flag)
        for (double v : values)
          if (v != 0 && v != 1) throw data::InputError(file, line_no, name, fmt::format("expected 0 or 1, got {}", v));
    key.apply(config, values);
    if (name == "mu_static" || name == "mu_kinetic") mu_line = line_no;
    if (name == "encoder_jitter" || name == "encoder_rate") jitter_line = line_no;
    if (name == "bit_depth" || name == "video_codec") bit_depth_line = line_no;
  }
  if (config.camera.bit_depth == 16 && config.camera.codec == VideoCodec::kMjpg)
    throw data::InputError(file, bit_depth_line, "bit_depth", "16 with video_codec mjpg: JPEG frames are 8-bit");
  if (!(2.0 * config.encoders.jitter_s * config.encoders.rate_hz < 1.0))
    throw data::InputError(file, jitter_line, "encoder_jitter",
                           fmt::format("{} s must stay below half the logging period ({} Hz)", config.encoders.jitter_s, config.encoders.rate_hz));
  if (config.plant.friction.mu_kinetic > config.plant.friction.mu_static)
    throw data::InputError(file, mu_line, "mu_kinetic", fmt::format("{} exceeds mu_static {}", config.plant.friction.mu_kinetic, config.plant.friction.mu_static));
}

}  // namespace omniloc::sim
