// Helpers for tests that open zenoh sessions: free loopback ports and waiting with a deadline.
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <functional>
#include <string>
#include <thread>

namespace vrp::testing {

inline uint16_t free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

inline bool wait_for(const std::function<bool()>& done, std::chrono::milliseconds limit = std::chrono::seconds(10)) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

// As the library's default config, with the deeper tx queue that keeps bursts from being dropped
// on a slow machine (a sanitizer build on two busy cores dropped some of 9 back-to-back messages).
inline std::string endpoint_config(const char* mode, const char* role, uint16_t port) {
  return std::string(R"({"mode":")") + mode + R"(",")" + role + R"(":{"endpoints":["tcp/127.0.0.1:)" +
         std::to_string(port) +
         R"("]},"scouting":{"multicast":{"enabled":false}},"transport":{"link":{"tx":{"queue":{"size":{"data":16}}}}}})";
}

}  // namespace vrp::testing
