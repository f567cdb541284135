// SocketCAN (specs/can-safety-node.md §8): a raw PF_CAN socket bound to an interface by name,
// non-blocking, kernel filters for the node's identifiers plus the same filter in user space
// (so behaviour does not depend on the kernel's); or an adopted descriptor (a socketpair end
// in tests: no bind, no kernel filters). The only file with <linux/can.h>.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hal/can/can_bus.hpp"

namespace pcnl::hal::can {

class SocketCanBus final : public CanBus {
 public:
  /// A real interface ("can0", "vcan0").
  explicit SocketCanBus(std::string ifname) : ifname_(std::move(ifname)) {}
  /// Adopts an open descriptor that carries 16-byte `struct can_frame` images (takes ownership).
  static SocketCanBus adopt(int fd);
  ~SocketCanBus() override { close(); }
  SocketCanBus(SocketCanBus&& o) noexcept
      : ifname_(std::move(o.ifname_)), fd_(o.fd_), adopted_(o.adopted_), accept_(std::move(o.accept_)) {
    o.fd_ = -1;
  }

  /// Only these identifiers (and error frames) are delivered; empty: everything.
  void set_filter(std::vector<std::uint32_t> ids) { accept_ = std::move(ids); }

  bool open(std::string& why) override;
  void close() noexcept override;
  int read(pcnl::can::Frame& out) noexcept override;
  int write(const pcnl::can::Frame& f) noexcept override;

  /// Whether this machine can open a raw CAN socket at all (for tests that need one).
  static bool kernel_supports_can(std::string& why);

 private:
  std::string ifname_;
  int fd_ = -1;
  bool adopted_ = false;
  std::vector<std::uint32_t> accept_;
};

}  // namespace pcnl::hal::can
