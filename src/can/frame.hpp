// A classic CAN 2.0A frame as the safety-node protocol sees it (no OS header here: the
// SocketCAN backend converts to and from `struct can_frame`).
#pragma once

#include <array>
#include <cstdint>

namespace pcnl::can {

struct Frame {
  std::uint32_t id = 0;  ///< 11-bit identifier; flags below in the top bits, as in can_id
  std::uint8_t len = 0;  ///< DLC 0..8
  std::array<std::uint8_t, 8> data{};
};

inline constexpr std::uint32_t kEffFlag = 0x80000000u;  ///< extended frame (never used here)
inline constexpr std::uint32_t kRtrFlag = 0x40000000u;  ///< remote request (never used here)
inline constexpr std::uint32_t kErrFlag = 0x20000000u;  ///< controller error frame
inline constexpr std::uint32_t kSffMask = 0x000007FFu;
/// Error-frame classes in the identifier of an error frame (linux/can/error.h).
inline constexpr std::uint32_t kErrBusOff = 0x00000040u;
inline constexpr std::uint32_t kErrRestarted = 0x00000100u;

}  // namespace pcnl::can
