// The FTDI seam of the Falcon (specs/falcon-protocol.md §2, §13): what the driver asks of the
// USB-serial bridge. The real link is libftdi1 (libftdi_link.hpp, the only file with USB
// calls); the simulated Falcon implements the same seam at the byte level. The driver's pauses
// (after a baud change) go through the link's wait_us, so a simulated link never really waits.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace pcnl::hal::falcon {

class FtdiLink {
 public:
  virtual ~FtdiLink() = default;
  virtual bool open(std::string& why) = 0;
  virtual void close() noexcept = 0;
  virtual bool set_baud(int baud) = 0;  ///< 9600, 140000 or 1456312 (→ 1.5 Mbaud)
  virtual bool set_latency_ms(int ms) = 0;
  virtual bool set_line_8n1_no_flow() = 0;
  virtual bool set_dtr(bool high) = 0;
  virtual bool set_rts(bool high) = 0;
  virtual bool purge() = 0;
  /// Resets the chip's serial side (SIO reset: line state and FIFOs), before the bootloader.
  virtual bool usb_reset() = 0;
  /// Lets `us` pass on the line (the settling pause after a baud change, spec §3.3 step 10,
  /// §12): sleeps on a real link; a simulated one advances its own time and returns at once.
  virtual void wait_us(int us) noexcept = 0;
  /// Bytes written, or −1 (unplugged, USB error).
  virtual int write(const std::uint8_t* p, std::size_t n) noexcept = 0;
  /// Bytes read within timeout_us (0 on timeout), or −1.
  virtual int read(std::uint8_t* p, std::size_t n, int timeout_us) noexcept = 0;
};

inline constexpr int kBaudBoot = 9600, kBaudUpload = 140000, kBaudRun = 1456312;

}  // namespace pcnl::hal::falcon
