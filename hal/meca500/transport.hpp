// How the Meca500 backend reaches its robot: a byte pipe with a clock. The real transport is a
// TCP socket (tcp_transport.hpp, the only file with socket calls); the simulated one is the
// robot model in-process with a virtual clock (sim_transport.hpp). send/recv, begin_open and
// poll_open never block; open() and wait() may, and are only used by the blocking lifecycle calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace pcnl::hal::meca500 {

/// Progress of a non-blocking connect.
enum class OpenStatus : std::uint8_t { pending, open, failed };

class Transport {
 public:
  virtual ~Transport() = default;
  /// Connects, blocking up to the transport's connect timeout; false with a reason.
  virtual bool open(std::string& why) = 0;
  /// Starts connecting without blocking: open, pending (poll_open() says when it is done), or
  /// failed with a reason (the address is bad, the link is down). Closes a previous connection.
  virtual OpenStatus begin_open(std::string& why) = 0;
  /// The progress of begin_open(), without blocking: pending, open, or failed with a reason
  /// (refused, unreachable, no answer within the connect timeout).
  virtual OpenStatus poll_open(std::string& why) = 0;
  virtual void close() noexcept = 0;
  /// Connected (not while a begun open is still pending).
  virtual bool is_open() const noexcept = 0;
  /// Bytes taken (possibly fewer than n), 0 when it would block, −1 when the link is broken.
  virtual long send(const char* p, std::size_t n) noexcept = 0;
  /// Bytes received, 0 when nothing is there now, −1 when the link closed.
  virtual long recv(char* p, std::size_t n) noexcept = 0;
  /// The fatal path: one attempt to send `n` bytes on the already open link. Async-signal-safe
  /// (no allocation, no locks); any thread; whatever does not go out at once is lost.
  virtual void panic_send(const char* p, std::size_t n) noexcept = 0;
  /// Monotonic time [ns] of this transport (virtual for the simulation).
  virtual std::int64_t now_ns() const noexcept = 0;
  /// Lets `ns` of time pass (sleep, or advance the virtual clock). Blocking lifecycle calls only.
  virtual void wait(std::int64_t ns) = 0;
  /// Where it connects, for messages ("127.0.0.1:10000", "the simulated robot").
  virtual const char* peer() const noexcept = 0;
};

}  // namespace pcnl::hal::meca500
