#pragma once
// Live sources for `omniloc live`: camera frames and encoder samples (docs/live.md).
//
// Camera: `DEVICE` (V4L2 index such as 0, or /dev/videoN), `FILE` (a video played at its own
// rate: frame k at k / fps) or `sim:SCENARIO` (the simulator, frames rendered when due).
// Frame time t_camera_s: device = steady-clock arrival time since the source opened; file =
// k / fps; sim = the simulated capture time. Rounded to 1 us (the precision of frames.csv),
// so that a recording replays with the very times the live tracker used.
// Encoders: `serial:/dev/ttyUSB0[:baud]`, `udp:PORT`, `file:encoders.csv` (played at the rate
// of its t column) or `sim`. One ASCII line `t,enc1,...,encN` per sample (t [s] on the
// encoder clock, raw counters as integers; N = the platform's wheels); blank lines, lines
// starting with '#' and a header starting with `t,` are ignored.
// Malformed-line rule: a line with the wrong field count, a non-number, a non-finite t or a t
// that does not increase is reported (source:line: field: reason) and skipped (counted);
// `max_consecutive_bad` malformed lines in a row throw data::InputError (the stream is not
// speaking the protocol). Over UDP a datagram may arrive after a newer one: a well-formed line
// whose t is not newer than the last sample is counted as late (late()) and dropped, without a
// warning per line (counters are cumulative, so it carries no motion the newer one lacks).

#include <omniloc/data/camera.h>
#include <omniloc/data/platform.h>
#include <omniloc/sim/simulator.h>

#include <chrono>
#include <functional>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace omniloc::live {

struct EncoderSample {
  double t_encoder_s = 0;
  std::vector<int64_t> ticks;  // one raw counter per wheel
};

class EncoderLineParser {
 public:
  // drop_late: a line with a t that does not increase is late (UDP reordering), not malformed.
  EncoderLineParser(std::string source, int wheel_count, int max_consecutive_bad = 10, bool drop_late = false);
  // The sample of one line (without its newline), or nothing for an ignored or malformed line.
  std::optional<EncoderSample> parse(std::string_view line);
  size_t lines() const { return lines_; }
  size_t malformed() const { return malformed_; }
  size_t late() const { return late_; }
  const std::string& source() const { return source_; }

 private:
  std::string source_;
  int wheel_count_, max_bad_;
  bool drop_late_;
  size_t lines_ = 0, malformed_ = 0, late_ = 0;
  int consecutive_bad_ = 0;
  bool have_t_ = false;
  double last_t_ = 0;
};

// Shared simulator run behind `sim:SCENARIO` and `--encoders sim`: simulated once at start,
// then replayed on a clock. speed = simulated seconds per wall second; 0 = no pacing (every
// frame as soon as the previous is processed; encoder samples up to each frame's time).
struct SimRun {
  sim::ScenarioConfig config;
  sim::SimResult result;
  data::CameraModel camera;
  double speed = 1.0;
  bool started = false;
  std::chrono::steady_clock::time_point wall_start;
  double t_start_s = 0;       // encoder clock at wall_start
  double t_latest_frame_s = 0;  // encoder clock of the last frame delivered
  // Encoder-clock time now (starts the clock on first use).
  double now();

  // Closed loop (--control): instead of simulating the scenario up front, the plant is stepped
  // (1 kHz, wheels driven at the commanded rates, sim::WheelDrive::kIdealRate) as frames fall
  // due, appending to result.truth_1khz, result.encoders and result.frames (no drops, no
  // occlusions). Command (Eq. (3) in rate form, through the nominal Jacobian at the estimated
  // heading): dtheta/dt = J(phi_hat) (xd_d + gain (x_d - x_hat)), x_hat = the newest live
  // estimate plus the commanded motion since its time (open loop until the first estimate).
  struct Loop;
  std::shared_ptr<Loop> loop;
  std::function<bool(double& t_s, Eigen::Vector3d& x_world)> estimate;  // newest live estimate
  bool advanceFrame();  // closed loop: steps to and appends the next frame; false at the end
};
std::shared_ptr<SimRun> makeSimRun(const std::string& scenario, uint64_t seed, double speed);
// The closed-loop run of --control (gain [1/s] of the pose feedback).
std::shared_ptr<SimRun> makeClosedLoopRun(const std::string& scenario, uint64_t seed, double speed, double gain_per_s);

class EncoderSource {
 public:
  virtual ~EncoderSource() = default;
  // Appends every sample that has arrived, without blocking. Throws data::InputError by the
  // malformed-line rule or on a read error.
  virtual void poll(std::vector<EncoderSample>& out) = 0;
  // No more samples will come (file or simulator exhausted).
  virtual bool finished() const { return false; }
  virtual size_t malformed() const { return 0; }
  virtual size_t late() const { return 0; }  // reordered UDP datagrams dropped
  // Blocks until data may have arrived or timeout_s has passed (a socket or port: poll(2)).
  virtual void wait(double timeout_s);
  virtual std::string name() const = 0;
};

class CameraSource {
 public:
  virtual ~CameraSource() = default;
  // Blocks until the next frame; false when the source delivers no more.
  virtual bool read(cv::Mat& frame, double& t_camera_s) = 0;
  virtual double fps() const = 0;
  virtual std::string name() const = 0;
};

// Throws data::InputError ("--encoders" / the device or file: reason) for a bad spec, a
// device that cannot be opened, a UDP port in use. `sim` needs a SimRun. speed scales the
// playback of a file (0 = everything at once).
std::unique_ptr<EncoderSource> openEncoderSource(const std::string& spec, int wheel_count, int max_consecutive_bad,
                                                 std::shared_ptr<SimRun> sim, double speed = 1.0);
// Throws data::InputError for a device or file that cannot be opened. `sim:` needs a SimRun.
// speed scales the playback of a file (0 = as fast as decoded).
std::unique_ptr<CameraSource> openCameraSource(const std::string& spec, std::shared_ptr<SimRun> sim, double speed);

}  // namespace omniloc::live
