// The Novint Falcon's runtime packets (specs/falcon-protocol.md §4): 16 bytes both ways,
// `<` … `>`, values as 0x41 + nibble, three int16 fields least-significant nibble first, and a
// control/status byte. A stream reader resynchronises on `<` with `>` at offset 15. Pure.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace pcnl::falcon {

using Packet = std::array<std::uint8_t, 16>;

/// LED bits of the command's byte 13 (the code-consistent map of spec §4.2).
enum Led : std::uint8_t { kLedGreen = 0x02, kLedBlue = 0x04, kLedRed = 0x08 };
inline constexpr std::uint8_t kHomingBit = 0x01;
inline constexpr int kMaxCommand = 4095;

struct Command {
  std::array<int, 3> motor{};  ///< counts, clamped to ±4095 when encoded
  std::uint8_t leds = 0;       ///< Led bits
  bool homing = true;          ///< keep set in every packet
};

struct Status {
  std::array<std::int16_t, 3> encoder{};  ///< counts
  std::uint8_t buttons = 0;               ///< bit 0 PLUS, 1 FORWARD, 2 CENTER, 3 MINUS
  std::uint8_t homed = 0;                 ///< bit i: motor i+1 homed
  bool all_homed() const { return homed == 0x7; }
};

Packet encode_command(const Command& c) noexcept;
bool decode_command(const Packet& p, Command& out) noexcept;  ///< for the simulated device
Packet encode_status(const Status& s) noexcept;               ///< for the simulated device
bool decode_status(const Packet& p, Status& out) noexcept;

/// Accumulates bytes and yields whole packets, dropping anything between them.
class PacketReader {
 public:
  void feed(const std::uint8_t* data, std::size_t n) noexcept;
  /// The next packet; false when none is complete.
  bool next(Packet& out) noexcept;
  std::uint32_t dropped_bytes() const { return dropped_; }
  /// Bytes held that are not yet a whole packet.
  std::size_t buffered() const { return len_; }
  void clear() noexcept { len_ = 0; }

 private:
  std::array<std::uint8_t, 256> buf_{};
  std::size_t len_ = 0;
  std::uint32_t dropped_ = 0;
};

}  // namespace pcnl::falcon
