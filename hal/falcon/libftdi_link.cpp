#include "hal/falcon/libftdi_link.hpp"

#include <ftdi.h>
#include <time.h>

// libftdi1 1.5 (Debian 12) added ftdi_tcioflush and deprecated ftdi_usb_purge_buffers, whose
// RX/TX naming was inverted; ftdi.h has no version macro, so the Makefile passes
// PCNL_LIBFTDI_VERSION (major·10000 + minor·100 + patch) from `pkg-config --modversion`.
// Older 1.x: the deprecated call, which purges both FIFOs just the same.
#ifndef PCNL_LIBFTDI_VERSION
#error "PCNL_LIBFTDI_VERSION is not defined: build through the Makefile, or pass -DPCNL_LIBFTDI_VERSION=10500 for libftdi1 1.5"
#endif
#if PCNL_LIBFTDI_VERSION >= 10500
#define PCNL_FTDI_PURGE ftdi_tcioflush
#else
#define PCNL_FTDI_PURGE ftdi_usb_purge_buffers
#endif

namespace pcnl::hal::falcon {

namespace {
constexpr int kVendor = 0x0403, kProduct = 0xCB48;

std::int64_t now_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000 + ts.tv_nsec / 1000;
}
}  // namespace

bool LibFtdiLink::open(std::string& why) {
  close();
  ctx_ = ftdi_new();
  if (!ctx_) return why = "ftdi_new failed", false;
  const int r = ftdi_usb_open_desc_index(ctx_, kVendor, kProduct, "FALCON HAPTIC", serial_.empty() ? nullptr : serial_.c_str(),
                                         static_cast<unsigned>(index_));
  if (r < 0) {
    why = std::string("no Novint Falcon (USB 0403:cb48, \"FALCON HAPTIC\") could be opened: ") + ftdi_get_error_string(ctx_) +
          " (is it plugged in, and does the udev rule give you access?)";
    close();
    return false;
  }
  return true;
}

void LibFtdiLink::close() noexcept {
  if (!ctx_) return;
  ftdi_usb_close(ctx_);
  ftdi_free(ctx_);
  ctx_ = nullptr;
}

bool LibFtdiLink::set_baud(int baud) { return ctx_ && ftdi_set_baudrate(ctx_, baud) == 0; }
bool LibFtdiLink::set_latency_ms(int ms) { return ctx_ && ftdi_set_latency_timer(ctx_, static_cast<unsigned char>(ms)) == 0; }
bool LibFtdiLink::set_line_8n1_no_flow() {
  return ctx_ && ftdi_set_line_property(ctx_, BITS_8, STOP_BIT_1, NONE) == 0 &&
         ftdi_setflowctrl(ctx_, SIO_DISABLE_FLOW_CTRL) == 0;
}
bool LibFtdiLink::set_dtr(bool high) { return ctx_ && ftdi_setdtr(ctx_, high ? 1 : 0) == 0; }
bool LibFtdiLink::set_rts(bool high) { return ctx_ && ftdi_setrts(ctx_, high ? 1 : 0) == 0; }
bool LibFtdiLink::purge() { return ctx_ && PCNL_FTDI_PURGE(ctx_) == 0; }
bool LibFtdiLink::usb_reset() { return ctx_ && ftdi_usb_reset(ctx_) == 0; }

void LibFtdiLink::wait_us(int us) noexcept {
  timespec ts{us / 1'000'000, static_cast<long>(us % 1'000'000) * 1000};
  while (nanosleep(&ts, &ts) != 0) {}  // EINTR: sleep the rest
}

int LibFtdiLink::write(const std::uint8_t* p, std::size_t n) noexcept {
  if (!ctx_) return -1;
  const int w = ftdi_write_data(ctx_, p, static_cast<int>(n));
  return w < 0 ? -1 : w;
}

int LibFtdiLink::read(std::uint8_t* p, std::size_t n, int timeout_us) noexcept {
  if (!ctx_) return -1;
  const std::int64_t end = now_us() + timeout_us;
  int got = 0;
  do {
    const int r = ftdi_read_data(ctx_, p + got, static_cast<int>(n) - got);
    if (r < 0) return -1;
    got += r;
    if (got > 0) return got;  // whatever arrived; the caller reassembles packets
  } while (now_us() < end);
  return got;
}

}  // namespace pcnl::hal::falcon
