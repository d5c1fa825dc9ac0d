#pragma once
// Scenario runner: the plant (plant.h) driven by per-wheel position servos (the paper's PID,
// Eq. (4), controller::Pid at 1 kHz on the motor angle read from the encoder) that track
// wheel-angle targets integrated from the reference (controller::Path) through the NOMINAL
// Jacobian, dtheta_target = g J(phi_d) dx_d (Eq. (1)/(3) applied to the reference).
// Output: the dataset folder of docs/dataset.md plus truth.json.
// Clocks: simulation time = encoder clock; t_camera = t_encoder - camera offset.

#include <omniloc/controller/pid.h>
#include <omniloc/controller/trajectory.h>
#include <omniloc/data/camera.h>
#include <omniloc/data/encoders.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/platform.h>
#include <omniloc/data/trajectory.h>
#include <omniloc/sim/plant.h>

#include <opencv2/core/mat.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace omniloc::sim {

struct ServoParams {
  double kp_Nm_per_rad = 1.3;     // Eq. (4), motor side
  double kv_Nms_per_rad = 0.04;
  double ki_Nm_per_rad_s = 16.0;
  double integral_limit_rad_s = 0.5;  // anti-windup: |integral of error| bound
  // (output limit: the motor torque limit)
  bool ideal = false;              // wheels follow their targets exactly (no servo error)
  bool true_geometry_targets = false;  // targets through the TRUE Jacobian (diagnostics)
  std::array<bool, kWheels> powered{true, true, true, true};  // unpowered: free-rolling
};

struct EncoderSimParams {
  double rate_hz = 200.0;           // logging rate (the servos run at 1 kHz)
  double jitter_s = 2e-4;           // timestamp jitter, uniform +-jitter (not on the first sample, t = 0)
  bool random_start = true;         // counters start at a random value
};

struct Interval {
  double t_start_s, t_end_s;
  int index;                        // 1-based wheel or LED
};

// The arm's COM moves linearly from wherever it is to `arm_com_body_m` over [t_start, t_end].
struct ArmMove {
  double t_start_s, t_end_s;
  Eigen::Vector2d arm_com_body_m;
};

// The frames writeVideo stores (FFV1, lossless, video.mkv): as rendered, or as an MJPG USB
// camera delivers them (mjpgLuma: JPEG at mjpg_quality, colour, 4:2:0, decoded to the luma the
// tracker uses).
enum class VideoCodec { kFfv1, kMjpg };

struct CameraSimParams {
  double fps = 30.0;
  double exposure_s = 0.008;
  double time_offset_s = 0.0375;    // t_encoder = t_camera + offset
  double drop_probability = 0.01;
  double noise_sigma = 2.0;          // sensor noise [DN, 8-bit scale]
  // Image effects (render/camera_render.h; defaults = render::CameraEffects'):
  double led_peak_dn = 180;          // LED spot peak at gain 1 [DN, 8-bit scale]; > 255 saturates
  double spot_sigma_px = 1.3;        // LED spot sigma before motion blur
  bool blooming = false;             // charge above the full well (255 DN) spills along the column
  double vignetting = 0.0;           // strength a of V = 1 - a (1 - cos^4 field angle)
  double gain = 1.0;                 // amplifier gain
  int bit_depth = 8;                 // 8 or 16 (renderSimFrame only: writeVideo writes 8-bit)
  VideoCodec codec = VideoCodec::kFfv1;
  int mjpg_quality = 90;             // JPEG quality 1..100 of VideoCodec::kMjpg
  std::vector<Interval> occlusions;  // LED occlusions, encoder clock (--config)
  bool random_occlusion = true;      // plus one seeded 0.6 s occlusion of a random LED
  // Static reflections (world [m]) and a bright distractor circling at distractor_height_m.
  std::vector<Eigen::Vector3d> reflections_world{{0.75, -0.55, 0.0}, {-0.65, 0.6, 0.0}};
  double distractor_height_m = 1.2;
  double distractor_radius_m = 0.8;
  double distractor_rate_radps = 0.3;
  double rolling_shutter_readout_s = 0.0;  // data::CameraModel's; 0 = global shutter
};

// Truth for encoder-based slip detection: a wheel slips DETECTABLY while it slips (|u_i| above
// the plant's slip threshold) and its slip over the test window centred there, as wheel angle
// along the residual direction, |n_i| |int u_i dt| / r over [t - T/2, t + T/2] (r nominal), exceeds z* times the encoder residual noise of that window,
// sqrt(q^2/6 + sigma_r^2 sum_j n_j^2 Theta_j^2) (quantisation q of the nominal encoder,
// relative radius tolerance sigma_r, Theta_j the wheel turns over the window; the model of
// odometry/slip.h), z* set by the false-alarm rate. Slip below it (a wheel creeping at the
// level of a radius error) is indistinguishable from rolling by any encoder test at that rate.
// Gaps shorter than one window are merged.
struct SlipTruthParams {
  double window_s = 0.1;
  double radius_tolerance = 0.01;
  double false_alarms_per_hour = 1.0;
};

struct ScenarioConfig {
  std::string name;
  uint64_t seed = 1;
  double dt_s = 1e-3;                // servo (and encoder sampling) period
  // Plant steps per servo period, the drive held (diagnostic: 1 is the default; more checks that
  // a result does not depend on the plant's integration step). Slip flags and the observer see
  // the last sub-step of each period.
  int physics_substeps = 1;
  double duration_s = 0.0;           // 0 = reference duration + 1 s
  PlantParams plant;
  std::vector<ArmMove> arm_moves;    // in time order, not overlapping
  ServoParams servo;
  data::Platform nominal;            // written to platform.yaml
  controller::Path reference{Eigen::Vector3d::Zero()};  // x_d(t) of the body origin
  EncoderSimParams encoders;
  CameraSimParams camera;
  SlipTruthParams slip_truth;
};

struct ScenarioInfo {
  const char* name;
  const char* summary;
};
const std::vector<ScenarioInfo>& scenarioCatalogue();

// Defaults (the paper's platform, nominal 0.1 m radius, 0.25 m half base) with the named
// scenario's reference and conditions; `seed` draws whatever the scenario randomises.
// Throws std::invalid_argument for an unknown name.
ScenarioConfig makeScenario(const std::string& name, uint64_t seed);
// The per-motor PID of the scenario's servos (ServoParams; output limit: motor 1's torque limit).
controller::PidGains servoGains(const ScenarioConfig& config);

// Applies a --config file of `key: value` lines ('#' comments); values are numbers or
// comma-separated lists. Throws data::InputError (file:line: key: reason).
void applyConfigFile(ScenarioConfig& config, const std::filesystem::path& path);
std::string configKeysHelp();

struct SimResult {
  data::EncoderLog encoders;
  data::Trajectory groundtruth;       // at the encoder samples' true instants, encoder clock
  data::Trajectory truth_1khz;        // every physics step (for rendering and tests)
  data::FrameLog frames;              // delivered frames, camera clock
  std::vector<int64_t> dropped_frames;
  std::vector<Interval> slips;        // [t_start, t_end, wheel]: |u| above the plant's slip threshold
  std::vector<Interval> detectable_slips;  // the same, detectable from the encoders (SlipTruthParams)
  std::vector<Interval> occlusions;   // [t_start, t_end, LED], encoder clock
  WheelArray slip_distance_m{};       // integral of |u_i| dt
  WheelArray mean_normal_load_N{};
  std::array<int64_t, kWheels> start_counts{};
  double duration_s = 0.0;
};

// `observer` (optional) sees the plant after every physics step, at the step's end time.
using StepObserver = std::function<void(double t_s, const Plant& plant)>;
SimResult simulate(const ScenarioConfig& config, const StepObserver& observer = {});
// Same, with the wheel drive of every 1 kHz step chosen by `drive_controller` instead of the
// scenario's wheel-angle servos (closed_loop.h): it sees the step's start time, the plant and
// the motor encoder counts (unwrapped, no start offset) and fills `drive`; unpowered wheels
// stay free-rolling whatever it sets.
using DriveController = std::function<void(double t_s, const Plant& plant,
                                           const std::array<int64_t, kWheels>& motor_counts, DriveArray& drive)>;
SimResult simulate(const ScenarioConfig& config, const StepObserver& observer, const DriveController& drive_controller);

// Writes platform.yaml, encoders.csv, frames.csv, groundtruth.tum and truth.json into `out`
// (created if needed).
void writeDataset(const ScenarioConfig& config, const SimResult& result, const std::filesystem::path& out);
std::string truthJson(const ScenarioConfig& config, const SimResult& result);

// Renders the delivered frames (omniloc::render, default ceiling camera) into out/video.mkv
// (FFV1, lossless, gray: the frames of renderSimFrame, so with VideoCodec::kMjpg after mjpgLuma) and
// writes out/camera.yaml; returns the frames written. `progress` draws a bar on stderr. Throws
// std::runtime_error when the video cannot be written and for bit_depth 16 (OpenCV 4.6's FFmpeg
// writer takes no 16-bit frames).
// Why not an MJPG .avi: OpenCV 4.6's FFmpeg writer ignores VIDEOWRITER_PROP_QUALITY, and its own
// MJPEG writer (cv::CAP_OPENCV_MJPEG) truncates the entropy-coded data of some frames (libjpeg:
// "premature end of data segment", the last 8 rows wrong; opencv/opencv#24171).
size_t writeVideo(const ScenarioConfig& config, const SimResult& result, const std::filesystem::path& out,
                  bool progress);
// An MJPG camera's frame as the tracker sees it: `gray` (CV_8UC1) as a colour frame (B = G = R),
// JPEG-encoded by libjpeg at `quality` (1..100; colour: 4:2:0 chroma), decoded to its luma Y
// (what vision::VideoReader's mjpg_luma path decodes). jpeg_bytes: the JPEG's size.
cv::Mat mjpgLuma(const cv::Mat& gray, int quality, size_t* jpeg_bytes = nullptr);
// The ceiling camera of writeVideo.
data::CameraModel simCamera(const ScenarioConfig& config);
// Delivered frame k of `result` (0-based row of result.frames) exactly as writeVideo renders
// it (noise seeded by (seed, k); with VideoCodec::kMjpg through mjpgLuma); CV_8UC1, CV_16UC1
// with bit_depth 16. Used by writeVideo and by live rendering.
cv::Mat renderSimFrame(const ScenarioConfig& config, const SimResult& result, const data::CameraModel& camera,
                       size_t k);
// Distractor position at time t (encoder clock).
Eigen::Vector3d distractorWorld(const CameraSimParams& camera, double t_s);

}  // namespace omniloc::sim
