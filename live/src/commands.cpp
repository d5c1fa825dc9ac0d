#include <omniloc/data/error.h>
#include <omniloc/live/commands.h>

#include <fcntl.h>
#include <netdb.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "serial_port.h"

namespace omniloc::live {
namespace {

// Writes whole lines to a file descriptor (serial port or file).
class FdSink : public CommandSink {
 public:
  FdSink(std::string name, int fd) : name_(std::move(name)), fd_(fd) {}
  ~FdSink() override { ::close(fd_); }
  void send(const WheelCommand& command) override {
    const std::string line = formatCommand(command);
    for (size_t done = 0; done < line.size();) {
      const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
      if (n > 0) done += static_cast<size_t>(n);
      else if (n < 0 && errno != EINTR && errno != EAGAIN)
        throw data::InputError(name_, 0, "--commands", fmt::format("write: {}", std::strerror(errno)));
    }
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  int fd_;
};

class UdpSink : public CommandSink {
 public:
  UdpSink(std::string name, int fd, sockaddr_storage addr, socklen_t len)
      : name_(std::move(name)), fd_(fd), addr_(addr), len_(len) {}
  ~UdpSink() override { ::close(fd_); }
  // A refused or unreachable port is the robot not listening yet, not a local failure: the
  // datagram is lost like any other.
  void send(const WheelCommand& command) override {
    const std::string line = formatCommand(command);
    if (::sendto(fd_, line.data(), line.size(), 0, reinterpret_cast<const sockaddr*>(&addr_), len_) < 0 &&
        errno != ECONNREFUSED && errno != EAGAIN && errno != EINTR && errno != ENETUNREACH && errno != EHOSTUNREACH)
      throw data::InputError(name_, 0, "--commands", fmt::format("sendto: {}", std::strerror(errno)));
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  int fd_;
  sockaddr_storage addr_;
  socklen_t len_;
};

}  // namespace

bool WheelCommand::isStop() const {
  return std::all_of(rate_radps.begin(), rate_radps.end(), [](double w) { return w == 0.0; });
}

std::string formatCommand(const WheelCommand& c) {
  std::string line = fmt::format("{},{:.6f}", c.seq, c.t_encoder_s);
  for (double w : c.rate_radps) fmt::format_to(std::back_inserter(line), ",{:.6f}", w == 0.0 ? 0.0 : w);
  line += '\n';
  return line;
}

std::optional<WheelCommand> parseCommand(std::string_view line, int wheel_count, std::string* error) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n')) line.remove_suffix(1);
  WheelCommand c;
  std::vector<std::string_view> fields;
  for (size_t pos = 0;;) {
    const size_t comma = line.find(',', pos);
    fields.push_back(line.substr(pos, comma == line.npos ? line.npos : comma - pos));
    if (comma == line.npos) break;
    pos = comma + 1;
  }
  if (static_cast<int>(fields.size()) != wheel_count + 2) {
    *error = fmt::format("{} fields, expected {} (seq, t and {} wheel rates)", fields.size(), wheel_count + 2, wheel_count);
    return std::nullopt;
  }
  auto number = [](std::string_view token, auto& v) {
    const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
    return r.ec == std::errc() && r.ptr == token.data() + token.size();
  };
  if (!number(fields[0], c.seq)) return *error = fmt::format("seq: not an unsigned integer: \"{}\"", fields[0]), std::nullopt;
  if (!number(fields[1], c.t_encoder_s) || !std::isfinite(c.t_encoder_s))
    return *error = fmt::format("t: not a finite number: \"{}\"", fields[1]), std::nullopt;
  for (int i = 0; i < wheel_count; ++i) {
    double w = 0;
    if (!number(fields[static_cast<size_t>(i) + 2], w) || !std::isfinite(w))
      return *error = fmt::format("w{}: not a finite number: \"{}\"", i + 1, fields[static_cast<size_t>(i) + 2]),
             std::nullopt;
    c.rate_radps.push_back(w);
  }
  return c;
}

std::unique_ptr<CommandSink> openCommandSink(const std::string& spec, double lines_per_s, int wheel_count) {
  const size_t colon = spec.find(':');
  const std::string kind = spec.substr(0, colon), rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "file" && !rest.empty()) {
    const int fd = ::open(rest.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) throw data::InputError(rest, 0, "--commands", fmt::format("cannot open: {}", std::strerror(errno)));
    return std::make_unique<FdSink>(rest, fd);
  }
  if (kind == "serial" && !rest.empty()) {
    std::string device;
    int baud = 0;
    const int fd = openSerialPort(rest, O_WRONLY | O_NOCTTY, "--commands", &device, &baud);
    // A line as long as it gets in practice: seq and t of 7-12 digits, rates like -12.345678.
    const double bytes_per_s = lines_per_s * (24.0 + 11.0 * wheel_count), capacity = baud / 10.0;
    if (bytes_per_s > 0.8 * capacity) {
      ::close(fd);
      throw data::InputError("--commands", 0, spec,
                             fmt::format("{:.0f} command lines a second of {} wheels need ~{:.0f} bytes/s, more than 80 % of "
                                         "the {:.0f} bytes/s of {} baud: lower --command-rate or raise the baud",
                                         lines_per_s, wheel_count, bytes_per_s, capacity, baud));
    }
    return std::make_unique<FdSink>(device, fd);
  }
  if (kind == "udp" && !rest.empty()) {
    const size_t c = rest.rfind(':');
    if (c == std::string::npos || c == 0)
      throw data::InputError("--commands", 0, spec, "expected udp:HOST:PORT");
    const std::string host = rest.substr(0, c), port = rest.substr(c + 1);
    int p = 0;
    const auto r = std::from_chars(port.data(), port.data() + port.size(), p);
    if (r.ec != std::errc() || r.ptr != port.data() + port.size() || p < 1 || p > 65535)
      throw data::InputError("--commands", 0, spec, "port must be an integer in 1..65535");
    addrinfo hints{}, *found = nullptr;
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    if (const int e = ::getaddrinfo(host.c_str(), port.c_str(), &hints, &found); e != 0)
      throw data::InputError("--commands", 0, spec, fmt::format("unknown host \"{}\": {}", host, ::gai_strerror(e)));
    sockaddr_storage addr{};
    std::memcpy(&addr, found->ai_addr, found->ai_addrlen);
    const socklen_t len = found->ai_addrlen;
    ::freeaddrinfo(found);
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw data::InputError("--commands", 0, spec, fmt::format("socket: {}", std::strerror(errno)));
    return std::make_unique<UdpSink>(spec, fd, addr, len);
  }
  throw data::InputError("--commands", 0, spec, "expected udp:HOST:PORT, serial:DEVICE[:BAUD] or file:PATH");
}

}  // namespace omniloc::live
