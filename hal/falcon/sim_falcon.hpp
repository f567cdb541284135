// A simulated Novint Falcon at the byte level, behind the FTDI seam (specs/falcon-protocol.md
// §13): no firmware after power-up; the bootloader handshake (DTR edge at 9600 baud, `LF C CR`
// → `LF D , CR`, optionally with a stray NUL), the `A` sync and the echoed upload; then the
// runtime protocol, one 16-byte status per 16-byte command, encoders from the grip position by
// IK, homing by pulling out and pushing in (or a hook), and the force the commands render.
// Faults: unplug (and the replug), stuck encoders, corrupted bytes, dropped replies, late replies (held back
// until the next command has arrived), and the stray NUL a baud change leaves on the line a few
// milliseconds later (gone only if the host waits before it purges). It logs the host's
// control calls (reset, purge, baud, waits, DTR/RTS…) so a test can check their order; its
// waits take no real time. Thread-safe: the driver's I/O thread and the test share it.
#pragma once

#include <chrono>
#include <deque>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "hal/falcon/ftdi_link.hpp"
#include "src/falcon/kinematics.hpp"
#include "src/falcon/packet.hpp"

namespace pcnl::hal::falcon {

class SimFalcon final : public FtdiLink {
 public:
  enum class Mode { no_firmware, boot_armed, boot_sync, uploading, running };
  struct Options {
    bool firmware_loaded = false;  ///< start with firmware (as after a previous load)
    double p_stray_nul = 0.0;      ///< probability of a 00 before the handshake reply
    double p_corrupt = 0.0;        ///< probability a runtime reply has a corrupted byte
    double p_drop = 0.0;           ///< probability a runtime reply is lost
    std::size_t min_upload = 64;   ///< echoed bytes before the switch to runtime counts
    double gain = 10000.0;         ///< counts per N·m (for the rendered force)
    int reply_delay_us = 0;        ///< hold every runtime reply this long (slow replies)
    /// The Falcon on its own supply: an unplug drops only the USB link and the firmware runs on
    /// (the default: it is lost, as after a power cut). Homing is lost either way.
    bool firmware_survives_unplug = false;
  };
  explicit SimFalcon(Options o) : opt_(o), mode_(o.firmware_loaded ? Mode::running : Mode::no_firmware) {}
  SimFalcon() : SimFalcon(Options{}) {}

  bool open(std::string& why) override;
  void close() noexcept override {}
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

  // ---- the test's side
  void set_grip(const pcnl::falcon::Vec3& p);  ///< device frame [m]
  void force_homed();
  void set_buttons(std::uint8_t b);
  /// The USB cable out (on) or back in (off): while out, every call fails; pulling it ends the
  /// homing and, unless firmware_survives_unplug, the firmware.
  void unplug(bool on = true);
  void stick_encoders(bool on);
  void set_reply_delay_us(int us);
  /// The next n replies each come one exchange late: held back until the next command has
  /// arrived, then delivered just before that command's own reply.
  void delay_replies(int n = 1);
  /// The next n replies are lost.
  void drop_replies(int n = 1);
  /// The host's control calls in order: "open", "reset", "purge", "baud 9600", "wait 5000",
  /// "dtr 1", "rts 0", "latency 16", "line", "write 3" (writes outside the runtime protocol).
  std::vector<std::string> events() const;
  std::uint64_t replies_sent() const;
  pcnl::falcon::Vec3 rendered_force() const;  ///< F from the last command, at the grip [N]
  std::array<int, 3> last_command() const;
  /// The same without waiting (the fatal path's witness): false when the lock is held.
  bool try_last_command(std::array<int, 3>& out) const noexcept;
  std::uint8_t last_leds() const;
  /// The driver is homing: its last command had the red LED on and not all arms are homed (a
  /// person at the grip would now pull it out and push it in).
  bool awaiting_homing() const;
  Mode mode() const;
  std::size_t uploaded() const;

 private:
  void runtime_packet(const pcnl::falcon::Packet& cmd);
  void log(std::string e);
  void deliver_due_nul();

  mutable std::mutex m_;
  Options opt_;
  Mode mode_;
  int baud_ = 0;
  bool dtr_ = false, unplugged_ = false, stuck_ = false;
  std::deque<std::uint8_t> rx_;  // bytes the host will read
  std::vector<std::uint8_t> in_;
  std::size_t uploaded_ = 0;
  pcnl::falcon::Vec3 grip_{0, 0, 0.125};
  std::uint8_t homed_ = 0, buttons_ = 0, leds_ = 0;
  std::array<std::int16_t, 3> frozen_{};
  std::array<int, 3> cmd_{};
  std::chrono::steady_clock::time_point not_before_{};
  bool was_out_[3] = {false, false, false};
  int delay_replies_ = 0, drop_replies_ = 0;
  std::vector<std::uint8_t> held_;  // a late reply, delivered after the next command
  bool nul_pending_ = false;        // a stray NUL on its way since the last baud change
  std::vector<std::string> events_;
  std::uint64_t replies_ = 0;
  std::mt19937_64 rng_{12345};
};

}  // namespace pcnl::hal::falcon
