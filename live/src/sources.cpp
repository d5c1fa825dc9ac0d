#include <omniloc/data/error.h>
#include <omniloc/controller/rate_control.h>
#include <omniloc/live/sources.h>

#include "serial_port.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <deque>
#include <numbers>
#include <filesystem>
#include <fstream>
#include <thread>

#include <fmt/format.h>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

namespace omniloc::live {
namespace {

using Clock = std::chrono::steady_clock;
double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
double roundMicro(double t_s) { return std::round(t_s * 1e6) * 1e-6; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

// A byte stream (serial port, UDP socket) cut into lines.
class LineStream : public EncoderSource {
 public:
  LineStream(std::string name, int fd, int wheels, int max_bad, bool sync, bool drop_late)
      : name_(std::move(name)), fd_(fd), parser_(name_, wheels, max_bad, drop_late), synced_(!sync) {}
  ~LineStream() override { ::close(fd_); }
  size_t malformed() const override { return parser_.malformed(); }
  size_t late() const override { return parser_.late(); }
  void wait(double timeout_s) override {
    pollfd p{fd_, POLLIN, 0};
    ::poll(&p, 1, static_cast<int>(std::ceil(timeout_s * 1e3)));
  }
  std::string name() const override { return name_; }

 protected:
  void feed(const char* data, size_t n, std::vector<EncoderSample>& out) {
    buffer_.append(data, n);
    size_t start = 0;
    for (size_t nl; (nl = buffer_.find('\n', start)) != std::string::npos; start = nl + 1) {
      const std::string_view line(buffer_.data() + start, nl - start);
      if (!synced_) {  // a serial port opened mid-line: the bytes before the first newline are not a line
        synced_ = true;
        continue;
      }
      if (auto s = parser_.parse(line)) out.push_back(std::move(*s));
    }
    buffer_.erase(0, start);
    if (buffer_.size() > 4096)
      throw data::InputError(name_, static_cast<int>(parser_.lines() + 1), "", "more than 4096 bytes without a newline");
  }
  std::string name_;
  int fd_;
  EncoderLineParser parser_;
  std::string buffer_;
  bool synced_;
};

class SerialSource : public LineStream {
 public:
  using LineStream::LineStream;
  void poll(std::vector<EncoderSample>& out) override {
    char buf[1024];
    for (;;) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n > 0) feed(buf, static_cast<size_t>(n), out);
      else if (n == 0 || errno == EAGAIN || errno == EWOULDBLOCK) return;
      else if (errno != EINTR) throw data::InputError(name_, 0, "", fmt::format("read: {}", std::strerror(errno)));
    }
  }
};

class UdpSource : public LineStream {
 public:
  using LineStream::LineStream;
  // One datagram holds one or more whole lines (a last line without '\n' is completed).
  void poll(std::vector<EncoderSample>& out) override {
    char buf[65536];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, MSG_DONTWAIT);
      if (n > 0) {
        feed(buf, static_cast<size_t>(n), out);
        if (buf[n - 1] != '\n') feed("\n", 1, out);
      } else if (n == 0 || errno == EAGAIN || errno == EWOULDBLOCK) return;
      else if (errno != EINTR) throw data::InputError(name_, 0, "", fmt::format("recv: {}", std::strerror(errno)));
    }
  }
};

// encoders.csv played at the rate of its t column (speed 0: all at once).
class FileSource : public EncoderSource {
 public:
  FileSource(const std::string& path, int wheels, int max_bad, double speed)
      : path_(path), in_(path), parser_(path, wheels, max_bad), speed_(speed) {
    if (!in_) throw data::InputError(path, 0, "--encoders", "cannot open file");
  }
  void poll(std::vector<EncoderSample>& out) override {
    const Clock::time_point now = Clock::now();
    for (;;) {
      if (!pending_) {
        std::string line;
        if (!std::getline(in_, line)) return void(eof_ = true);
        pending_ = parser_.parse(line);
        if (!pending_) continue;
        if (!started_) started_ = true, t0_ = pending_->t_encoder_s, wall0_ = now;
      }
      if (speed_ > 0 && (pending_->t_encoder_s - t0_) / speed_ > seconds(now - wall0_)) return;
      out.push_back(std::move(*pending_));
      pending_.reset();
    }
  }
  bool finished() const override { return eof_ && !pending_; }
  size_t malformed() const override { return parser_.malformed(); }
  std::string name() const override { return path_; }

 private:
  std::string path_;
  std::ifstream in_;
  EncoderLineParser parser_;
  double speed_;
  std::optional<EncoderSample> pending_;
  bool started_ = false, eof_ = false;
  double t0_ = 0;
  Clock::time_point wall0_;
};

class SimEncoders : public EncoderSource {
 public:
  explicit SimEncoders(std::shared_ptr<SimRun> sim) : sim_(std::move(sim)) {}
  void poll(std::vector<EncoderSample>& out) override {
    const data::EncoderLog& log = sim_->result.encoders;
    const double now = sim_->now();
    for (; next_ < log.size() && roundMicro(log.t_encoder_s[next_]) <= now; ++next_) {
      EncoderSample s;
      s.t_encoder_s = roundMicro(log.t_encoder_s[next_]);
      for (int i = 0; i < log.wheel_count; ++i) s.ticks.push_back(log.at(next_, i));
      out.push_back(std::move(s));
    }
  }
  bool finished() const override { return !sim_->loop && next_ >= sim_->result.encoders.size(); }
  std::string name() const override { return "sim"; }

 private:
  std::shared_ptr<SimRun> sim_;
  size_t next_ = 0;
};

class CaptureSource : public CameraSource {
 public:
  CaptureSource(std::string name, cv::VideoCapture capture, bool file, double speed)
      : name_(std::move(name)), capture_(std::move(capture)), file_(file), speed_(speed) {
    fps_ = capture_.get(cv::CAP_PROP_FPS);
    if (!(fps_ > 0 && fps_ < 1000)) fps_ = 30;
    start_ = Clock::now();
  }
  bool read(cv::Mat& frame, double& t_camera_s) override {
    if (file_) {
      t_camera_s = roundMicro(static_cast<double>(k_) / fps_);
      if (speed_ > 0) std::this_thread::sleep_until(start_ + std::chrono::duration_cast<Clock::duration>(
                                                                 std::chrono::duration<double>(t_camera_s / speed_)));
    }
    if (!capture_.read(frame) || frame.empty()) return false;
    if (!file_) t_camera_s = roundMicro(seconds(Clock::now() - start_));
    ++k_;
    return true;
  }
  double fps() const override { return fps_; }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  cv::VideoCapture capture_;
  bool file_;
  double speed_, fps_;
  size_t k_ = 0;
  Clock::time_point start_;
};

class SimCamera : public CameraSource {
 public:
  explicit SimCamera(std::shared_ptr<SimRun> sim) : sim_(std::move(sim)) {}
  bool read(cv::Mat& frame, double& t_camera_s) override {
    if (sim_->loop && k_ >= sim_->result.frames.size() && !sim_->advanceFrame()) return false;
    const sim::SimResult& r = sim_->result;
    if (k_ >= r.frames.size()) return false;
    const double offset = sim_->config.camera.time_offset_s;
    const double t_encoder = r.frames.t_camera_s[k_] + offset;
    if (sim_->speed > 0) {
      const double wait_s = t_encoder - sim_->now();
      if (wait_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait_s / sim_->speed));
    }
    frame = sim::renderSimFrame(sim_->config, r, sim_->camera, k_);
    t_camera_s = roundMicro(r.frames.t_camera_s[k_]);
    sim_->t_latest_frame_s = t_encoder;
    ++k_;
    return true;
  }
  double fps() const override { return sim_->config.camera.fps; }
  std::string name() const override { return "sim:" + sim_->config.name; }

 private:
  std::shared_ptr<SimRun> sim_;
  size_t k_ = 0;
};

speed_t baudConstant(int baud) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return 0;
  }
}

}  // namespace

int openSerialPort(const std::string& spec, int flags, const std::string& option, std::string* device_out,
                   int* baud_out) {
  std::string device = spec;
  int baud = 115200;
  if (const size_t c = spec.rfind(':'); c != std::string::npos) {
    device = spec.substr(0, c);
    const std::string b = spec.substr(c + 1);
    const auto r = std::from_chars(b.data(), b.data() + b.size(), baud);
    if (r.ec != std::errc() || r.ptr != b.data() + b.size() || !baudConstant(baud))
      throw data::InputError(option, 0, "serial:" + spec,
                             fmt::format("baud \"{}\" not one of 9600 19200 38400 57600 115200 230400 460800 921600", b));
  }
  const int fd = ::open(device.c_str(), flags);
  if (fd < 0) throw data::InputError(device, 0, option, fmt::format("cannot open serial port: {}", std::strerror(errno)));
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    throw data::InputError(device, 0, option, fmt::format("not a serial port: {}", std::strerror(err)));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  ::cfsetispeed(&tio, baudConstant(baud));
  ::cfsetospeed(&tio, baudConstant(baud));
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    throw data::InputError(device, 0, option, fmt::format("cannot configure serial port: {}", std::strerror(err)));
  }
  *device_out = device;
  if (baud_out) *baud_out = baud;
  return fd;
}

EncoderLineParser::EncoderLineParser(std::string source, int wheel_count, int max_consecutive_bad, bool drop_late)
    : source_(std::move(source)), wheel_count_(wheel_count), max_bad_(max_consecutive_bad), drop_late_(drop_late) {}

void EncoderSource::wait(double timeout_s) { std::this_thread::sleep_for(std::chrono::duration<double>(timeout_s)); }

std::optional<EncoderSample> EncoderLineParser::parse(std::string_view raw) {
  ++lines_;
  const std::string_view line = trim(raw);
  if (line.empty() || line.front() == '#' || line.starts_with("t,")) return std::nullopt;
  std::string field, reason;
  auto fail = [&](std::string f, std::string r) { field = std::move(f), reason = std::move(r); };
  EncoderSample s;
  size_t pos = 0;
  int index = 0;
  for (;; ++index) {
    const size_t comma = line.find(',', pos);
    const std::string_view token = trim(line.substr(pos, comma == std::string_view::npos ? line.npos : comma - pos));
    if (index > wheel_count_) break;
    if (index == 0) {
      double t = 0;
      const auto r = std::from_chars(token.data(), token.data() + token.size(), t);
      if (r.ec != std::errc() || r.ptr != token.data() + token.size() || !std::isfinite(t)) {
        fail("t", fmt::format("not a finite number: \"{}\"", token));
        break;
      }
      s.t_encoder_s = t;
    } else {
      int64_t v = 0;
      const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
      if (r.ec != std::errc() || r.ptr != token.data() + token.size()) {
        fail(fmt::format("enc{}", index), fmt::format("not an integer: \"{}\"", token));
        break;
      }
      s.ticks.push_back(v);
    }
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  if (reason.empty()) {
    const int fields = static_cast<int>(std::count(line.begin(), line.end(), ',')) + 1;
    if (fields != wheel_count_ + 1)
      fail("", fmt::format("{} fields, expected {} (t and {} counters)", fields, wheel_count_ + 1, wheel_count_));
    else if (have_t_ && !(s.t_encoder_s > last_t_)) {
      if (drop_late_) {
        ++late_;
        return std::nullopt;
      }
      fail("t", fmt::format("{} does not increase (last {})", s.t_encoder_s, last_t_));
    }
  }
  if (reason.empty()) {
    consecutive_bad_ = 0;
    have_t_ = true, last_t_ = s.t_encoder_s;
    return s;
  }
  ++malformed_;
  const data::InputError error(source_, static_cast<int>(lines_), field, reason);
  if (++consecutive_bad_ >= max_bad_)
    throw data::InputError(source_, static_cast<int>(lines_), field,
                           fmt::format("{} ({} malformed lines in a row: not the t,enc1,...,enc{} protocol)", reason,
                                       consecutive_bad_, wheel_count_));
  spdlog::warn("{} (line skipped)", error.what());
  return std::nullopt;
}

double SimRun::now() {
  if (!started) started = true, wall_start = Clock::now(), t_start_s = t_latest_frame_s;
  const double paced = speed > 0 ? t_start_s + speed * seconds(Clock::now() - wall_start) : t_latest_frame_s;
  return std::max(paced, t_latest_frame_s);
}

struct SimRun::Loop {
  Loop(const sim::ScenarioConfig& c, double gain)
      : plant(c.plant, c.reference.sample(0).x_world), control(c.nominal, gain) {}
  sim::Plant plant;
  controller::WheelRateController control;
  double t_s = 0, end_s = 0;
  int64_t step = 0, log_every = 1, next_frame = 0;
  std::deque<std::pair<double, Eigen::Vector3d>> commands;  // (t, commanded world twist), last second
};

bool SimRun::advanceFrame() {
  Loop& L = *loop;
  const double t_frame = (static_cast<double>(L.next_frame) + 0.5) / config.camera.fps;  // exposure middle, encoder clock
  if (t_frame + 0.5 * config.camera.exposure_s > L.end_s) return false;
  const data::Platform& nom = config.nominal;
  const double counts_per_wheel_rad = nom.gear_ratio * nom.encoder_counts_per_rev / (2.0 * std::numbers::pi);
  auto logEncoders = [&] {
    result.encoders.t_encoder_s.push_back(L.t_s);
    for (int i = 0; i < sim::kWheels; ++i) {
      int64_t v = static_cast<int64_t>(std::floor(L.plant.wheelAngle()[static_cast<size_t>(i)] * counts_per_wheel_rad));
      if (nom.encoder_bits > 0) {
        const int64_t range = int64_t{1} << nom.encoder_bits;
        v = ((v % range) + range) % range;
      }
      result.encoders.ticks.push_back(v);
    }
  };
  if (L.step == 0 && result.truth_1khz.size() == 0) {
    const Eigen::Vector3d x = L.plant.T_world_body();
    result.truth_1khz.push_back(0.0, mrpt::math::TPose2D(x(0), x(1), x(2)));
    logEncoders();
  }
  const double dt = config.dt_s;
  while (L.t_s < t_frame + 0.5 * config.camera.exposure_s + dt) {
    const controller::ReferenceSample ref = config.reference.sample(L.t_s);
    Eigen::Vector3d x_hat = ref.x_world, x_e;
    double t_e = 0;
    if (estimate && estimate(t_e, x_e)) {
      x_hat = x_e;
      for (const auto& [t_c, v] : L.commands)
        if (t_c >= t_e) x_hat += v * dt;
    }
    const Eigen::Vector3d v = L.control.worldTwist(ref, x_hat);
    const Eigen::VectorXd rates = L.control.wheelRates(v, x_hat(2));
    sim::DriveArray drive;
    for (int i = 0; i < sim::kWheels; ++i) {
      drive[static_cast<size_t>(i)].mode = sim::WheelDrive::Mode::kIdealRate;
      drive[static_cast<size_t>(i)].rate_radps = rates(i);
    }
    L.commands.emplace_back(L.t_s, v);
    while (L.commands.front().first < L.t_s - 1.0) L.commands.pop_front();
    L.plant.step(dt, drive);
    ++L.step;
    L.t_s = static_cast<double>(L.step) * dt;
    const Eigen::Vector3d x = L.plant.T_world_body();
    result.truth_1khz.push_back(L.t_s, mrpt::math::TPose2D(x(0), x(1), x(2)));
    if (L.step % L.log_every == 0) logEncoders();
  }
  result.frames.frame.push_back(L.next_frame++);
  result.frames.t_camera_s.push_back(t_frame - config.camera.time_offset_s);
  return true;
}

std::shared_ptr<SimRun> makeClosedLoopRun(const std::string& scenario, uint64_t seed, double speed, double gain) {
  auto run = std::make_shared<SimRun>();
  try {
    run->config = sim::makeScenario(scenario, seed);
  } catch (const std::invalid_argument& e) {
    throw data::InputError("--control", 0, scenario, e.what());
  }
  run->camera = sim::simCamera(run->config);
  run->speed = speed;
  run->loop = std::make_shared<SimRun::Loop>(run->config, gain);
  run->loop->end_s = run->config.duration_s > 0 ? run->config.duration_s : run->config.reference.duration_s() + 1.0;
  run->loop->log_every = std::max<int64_t>(1, std::llround(1.0 / (run->config.encoders.rate_hz * run->config.dt_s)));
  run->result.encoders.wheel_count = sim::kWheels;
  run->t_latest_frame_s = 0.5 / run->config.camera.fps;
  return run;
}

std::shared_ptr<SimRun> makeSimRun(const std::string& scenario, uint64_t seed, double speed) {
  auto run = std::make_shared<SimRun>();
  try {
    run->config = sim::makeScenario(scenario, seed);
  } catch (const std::invalid_argument& e) {
    throw data::InputError("--camera", 0, "sim:" + scenario, e.what());
  }
  run->result = sim::simulate(run->config);
  run->camera = sim::simCamera(run->config);
  run->speed = speed;
  if (!run->result.frames.size()) throw data::InputError("--camera", 0, "sim:" + scenario, "the simulation delivered no frames");
  run->t_latest_frame_s = run->result.frames.t_camera_s[0] + run->config.camera.time_offset_s;
  return run;
}

std::unique_ptr<EncoderSource> openEncoderSource(const std::string& spec, int wheels, int max_bad,
                                                 std::shared_ptr<SimRun> sim, double speed) {
  if (spec == "sim") {
    if (!sim) throw data::InputError("--encoders", 0, "sim", "needs --camera sim:SCENARIO (the same simulation)");
    return std::make_unique<SimEncoders>(std::move(sim));
  }
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon), rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "file" && !rest.empty()) return std::make_unique<FileSource>(rest, wheels, max_bad, speed);
  if (kind == "udp" && !rest.empty()) {
    int port = 0;
    const auto r = std::from_chars(rest.data(), rest.data() + rest.size(), port);
    if (r.ec != std::errc() || r.ptr != rest.data() + rest.size() || port < 1 || port > 65535)
      throw data::InputError("--encoders", 0, spec, "port must be an integer in 1..65535");
    const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) throw data::InputError("--encoders", 0, spec, fmt::format("socket: {}", std::strerror(errno)));
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port));
    addr.sin_addr.s_addr = htonl(INADDR_ANY);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      const int err = errno;
      ::close(fd);
      throw data::InputError("--encoders", 0, spec,
                             fmt::format("cannot listen on UDP port {}: {}", port, std::strerror(err)));
    }
    return std::make_unique<UdpSource>(spec, fd, wheels, max_bad, false, true);
  }
  if (kind == "serial" && !rest.empty()) {
    std::string device;
    const int fd = openSerialPort(rest, O_RDONLY | O_NOCTTY | O_NONBLOCK, "--encoders", &device);
    ::tcflush(fd, TCIFLUSH);
    return std::make_unique<SerialSource>(device, fd, wheels, max_bad, true, false);
  }
  throw data::InputError("--encoders", 0, spec, "expected serial:DEVICE[:BAUD], udp:PORT, file:PATH or sim");
}

std::unique_ptr<CameraSource> openCameraSource(const std::string& spec, std::shared_ptr<SimRun> sim, double speed) {
  if (spec.starts_with("sim:")) {
    if (!sim) throw std::logic_error("openCameraSource: sim: without a SimRun");
    return std::make_unique<SimCamera>(std::move(sim));
  }
  int index = -1;
  const auto r = std::from_chars(spec.data(), spec.data() + spec.size(), index);
  const bool is_index = r.ec == std::errc() && r.ptr == spec.data() + spec.size() && index >= 0;
  const bool is_device = is_index || spec.starts_with("/dev/");
  if (!is_index && !std::filesystem::exists(spec))
    throw data::InputError(spec, 0, "--camera", is_device ? "no such device" : "no such file");
  cv::VideoCapture capture;
  if (is_index) capture.open(index, cv::CAP_V4L2);
  else if (is_device) capture.open(spec, cv::CAP_V4L2);
  else capture.open(spec, cv::CAP_FFMPEG);
  if (!capture.isOpened() && !is_index && !is_device) capture.open(spec);
  if (!capture.isOpened())
    throw data::InputError(is_index ? "/dev/video" + spec : spec, 0, "--camera",
                           is_device ? "cannot open the camera (no such V4L2 device, or busy)" : "cannot open the video");
  return std::make_unique<CaptureSource>(spec, std::move(capture), !is_device, speed);
}

}  // namespace omniloc::live
