// How the Meca500 backend reaches its robot: a byte pipe with a clock. The real transport is a
// TCP socket (tcp_transport.hpp, the only file with socket calls); the simulated one is the
// robot model in-process with a virtual clock (sim_transport.hpp). send/recv never block;
// wait() may, and is only used by the lifecycle calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace pcnl::hal::meca500 {

class Transport {
 public:
  virtual ~Transport() = default;
  /// Connects; false with a reason.
  virtual bool open(std::string& why) = 0;
  virtual void close() noexcept = 0;
  virtual bool is_open() const noexcept = 0;
  /// Bytes taken (possibly fewer than n), 0 when it would block, −1 when the link is broken.
  virtual long send(const char* p, std::size_t n) noexcept = 0;
  /// Bytes received, 0 when nothing is there now, −1 when the link closed.
  virtual long recv(char* p, std::size_t n) noexcept = 0;
  /// Monotonic time [ns] of this transport (virtual for the simulation).
  virtual std::int64_t now_ns() const noexcept = 0;
  /// Lets `ns` of time pass (sleep, or advance the virtual clock). Lifecycle calls only.
  virtual void wait(std::int64_t ns) = 0;
};

}  // namespace pcnl::hal::meca500
