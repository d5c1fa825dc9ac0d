#pragma once
// Wheel commands to a real robot: the command line protocol and the sinks that carry it
// (docs/live.md, "Driving a robot").
//
// One ASCII line per control step, '\n'-terminated:
//   seq,t,w1,...,wN
//   17,3.210000,1.234567,-0.500000,0.000000,2.000000
// seq: step counter from 0, +1 per line (a gap = lines lost on the way); t [s]: the encoder-clock
// time of the newest encoder sample the command was computed from (the robot compares it with
// its own clock to see how old the command is); wI [rad/s]: angular-velocity set-point of wheel
// I (the platform's wheel order and sign, at the wheel, not the motor). All zeros: stop. The
// robot's own servos track the set-points (Eq. (4)); a robot should stop by itself when no
// line has come for a while (scripts/robot-sim.py: 0.3 s).
//
// Sinks: `udp:HOST:PORT` (one datagram per line, IPv4 host name or address), `serial:DEV[:BAUD]`
// (raw 8N1, as the encoder source), `file:PATH` (the lines appended to a file, for dry runs).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace omniloc::live {

struct WheelCommand {
  uint64_t seq = 0;
  double t_encoder_s = 0;
  std::vector<double> rate_radps;  // one set-point per wheel
  bool isStop() const;
};

// The line with its newline: t with 6 decimals, rates with 6 significant decimals.
std::string formatCommand(const WheelCommand& command);
// The command of one line (without its newline), or nothing with *error set ("FIELD: reason").
std::optional<WheelCommand> parseCommand(std::string_view line, int wheel_count, std::string* error);

class CommandSink {
 public:
  virtual ~CommandSink() = default;
  // Sends one line. Throws data::InputError when the sink fails (a serial port gone, a host
  // unreachable is not an error for UDP: datagrams are fire and forget).
  virtual void send(const WheelCommand& command) = 0;
  virtual std::string name() const = 0;
};

// Throws data::InputError ("--commands", spec, reason) for a bad spec, an unknown host, a
// device that cannot be opened. A serial sink is also refused when `lines_per_s` command lines
// of `wheel_count` rates would need more than 80 % of its baud (10 bits a byte, 8N1): the writes
// would block the loop and delay every command.
std::unique_ptr<CommandSink> openCommandSink(const std::string& spec, double lines_per_s = 0, int wheel_count = 0);

}  // namespace omniloc::live
