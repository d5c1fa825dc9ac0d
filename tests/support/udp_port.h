#pragma once
// Free loopback UDP ports for the live tests (a race with other processes is possible but
// unlikely).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <vector>

#include <gtest/gtest.h>

namespace omniloc::test {

// A UDP socket bound to a free loopback port, left open in fd (the caller closes it); the port.
inline int boundUdpPort(int& fd) {
  fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  return ntohs(a.sin_port);
}

// n distinct ports that were free a moment ago (bound together, then closed).
inline std::vector<int> freeUdpPorts(int n) {
  std::vector<int> fds(static_cast<size_t>(n)), ports;
  for (int& fd : fds) ports.push_back(boundUdpPort(fd));
  for (int fd : fds) ::close(fd);
  return ports;
}

}  // namespace omniloc::test
