// The Meca500's control port over POSIX TCP: a blocking connect with a timeout, then a
// non-blocking socket with TCP_NODELAY (small streamed commands must not wait for Nagle).
#pragma once

#include <string>

#include "hal/meca500/transport.hpp"

namespace pcnl::hal::meca500 {

class TcpTransport final : public Transport {
 public:
  /// `host` is a literal IPv4 address (the robot's default is 192.168.0.100).
  TcpTransport(std::string host, int port, double connect_timeout_s = 10.0)
      : host_(std::move(host)), port_(port), timeout_(connect_timeout_s) {}
  ~TcpTransport() override { close(); }

  bool open(std::string& why) override;
  void close() noexcept override;
  bool is_open() const noexcept override { return fd_ >= 0; }
  long send(const char* p, std::size_t n) noexcept override;
  long recv(char* p, std::size_t n) noexcept override;
  std::int64_t now_ns() const noexcept override;
  void wait(std::int64_t ns) override;

 private:
  std::string host_;
  int port_;
  double timeout_;
  int fd_ = -1;
};

}  // namespace pcnl::hal::meca500
