// The Meca500's control port over POSIX TCP: a non-blocking socket with TCP_NODELAY (small
// streamed commands must not wait for Nagle). The connect is non-blocking too (begin_open, then
// poll_open per loop iteration, with the connect timeout), so a reconnect never stalls the
// loop; open() is the same connect waited out, for the blocking lifecycle calls.
#pragma once

#include <atomic>
#include <string>

#include "hal/meca500/transport.hpp"

namespace pcnl::hal::meca500 {

class TcpTransport final : public Transport {
 public:
  /// `host` is a literal IPv4 address (the robot's default is 192.168.0.100).
  TcpTransport(std::string host, int port, double connect_timeout_s = 10.0)
      : host_(std::move(host)), port_(port), timeout_(connect_timeout_s), peer_(host_ + ":" + std::to_string(port_)) {}
  ~TcpTransport() override { close(); }

  bool open(std::string& why) override;
  OpenStatus begin_open(std::string& why) override;
  OpenStatus poll_open(std::string& why) override;
  void close() noexcept override;
  bool is_open() const noexcept override { return fd_ >= 0 && !connecting_; }
  long send(const char* p, std::size_t n) noexcept override;
  long recv(char* p, std::size_t n) noexcept override;
  /// One ::send(MSG_NOSIGNAL | MSG_DONTWAIT) on the open socket (an atomic descriptor).
  void panic_send(const char* p, std::size_t n) noexcept override;
  std::int64_t now_ns() const noexcept override;
  void wait(std::int64_t ns) override;
  const char* peer() const noexcept override { return peer_.c_str(); }

 private:
  OpenStatus give_up(std::string& why, const std::string& reason);

  std::string host_;
  int port_;
  double timeout_;
  std::string peer_;
  std::atomic<int> fd_{-1};  // read by panic_send from any thread
  bool connecting_ = false;
  std::int64_t connect_deadline_ns_ = 0;
  static_assert(std::atomic<int>::is_always_lock_free, "panic_send needs a lock-free descriptor");
};

}  // namespace pcnl::hal::meca500
