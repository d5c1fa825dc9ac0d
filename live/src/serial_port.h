#pragma once
// POSIX serial ports and UDP sockets for the encoder sources and the command sinks.

#include <string>

namespace omniloc::live {

// "DEVICE[:BAUD]" (BAUD in 9600 ... 921600, default 115200) opened raw 8N1 with `flags`
// (O_RDONLY / O_WRONLY, plus O_NONBLOCK). Throws data::InputError (option, spec) for a bad
// baud, a device that cannot be opened or is not a tty. *device gets the path, *baud (if given)
// the baud rate.
int openSerialPort(const std::string& spec, int flags, const std::string& option, std::string* device,
                   int* baud = nullptr);

}  // namespace omniloc::live
