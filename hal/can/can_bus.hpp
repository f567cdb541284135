// A CAN bus as the safety-node backend uses it: one frame per read or write, never blocking.
// Backends: SocketCAN on an interface (socketcan_bus.hpp), or any descriptor carrying
// `struct can_frame` images — a socketpair in tests, since CI machines lack PF_CAN and vcan.
#pragma once

#include <string>

#include "src/can/frame.hpp"

namespace pcnl::hal::can {

class CanBus {
 public:
  virtual ~CanBus() = default;
  virtual bool open(std::string& why) = 0;
  virtual void close() noexcept = 0;
  /// 1: a frame in `out`; 0: none now; −1: the bus is down.
  virtual int read(pcnl::can::Frame& out) noexcept = 0;
  /// 1: sent; 0: dropped (TX queue full: count it, never block); −1: the bus is down.
  virtual int write(const pcnl::can::Frame& f) noexcept = 0;
};

}  // namespace pcnl::hal::can
