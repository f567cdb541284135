// The Falcon's FTDI bridge over libftdi1: opened by VID 0x0403 / PID 0xCB48 (and description
// "FALCON HAPTIC", optional index or serial). libftdi strips the two modem-status bytes.
// Needs libftdi1 ≥ 1.5 for its purge (ftdi_tcioflush); older 1.x builds fall back to the
// since-deprecated ftdi_usb_purge_buffers (the Makefile passes the version from pkg-config).
#pragma once

#include <string>

#include "hal/falcon/ftdi_link.hpp"

struct ftdi_context;

namespace pcnl::hal::falcon {

class LibFtdiLink final : public FtdiLink {
 public:
  explicit LibFtdiLink(int index = 0, std::string serial = "") : index_(index), serial_(std::move(serial)) {}
  ~LibFtdiLink() override { close(); }

  bool open(std::string& why) override;
  void close() noexcept override;
  bool set_baud(int baud) override;
  bool set_latency_ms(int ms) override;
  bool set_line_8n1_no_flow() override;
  bool set_dtr(bool high) override;
  bool set_rts(bool high) override;
  bool purge() override;
  bool usb_reset() override;
  void wait_us(int us) noexcept override;
  int write(const std::uint8_t* p, std::size_t n) noexcept override;
  int read(std::uint8_t* p, std::size_t n, int timeout_us) noexcept override;

 private:
  int index_;
  std::string serial_;
  ftdi_context* ctx_ = nullptr;
};

}  // namespace pcnl::hal::falcon
