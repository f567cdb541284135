// The Novint Falcon backend (specs/falcon-protocol.md §3, §5, §11) on any FtdiLink.
//
//   configure   open; normal mode; firmware check (10 rounds); if none, load the user's image
//               (options.firmware_path, never bundled) with up to `load_attempts` tries,
//               tolerating the stray NUL; confirm
//   activate    start the ~1 kHz I/O thread; wait until all three arms report homed (the user
//               pulls the grip out, then pushes it in); red LED until then, green after
//   read()      the newest state from the I/O thread (lock-free): position by FK [m, device
//               frame], buttons, homed; no_new_sample, or disconnected after a link fault
//   write()     the force to render [N, device frame]; the I/O thread converts it at the newest
//               position (zero until homed; clamped) — never blocks
//   deactivate  zero torque, stop the thread; cleanup closes
// Faults: no valid reply for 100 ms (resend after 5 ms), a USB error, or encoders that stop
// changing while a force is rendered (stuck) → zero torque and the device reports disconnected.
// Late replies: the protocol has no sequence numbers, so the driver counts the writes still
// owed a reply; before each exchange it discards what answers an earlier write (counted in
// stale_bytes / late_replies: leftovers of the last read always, the link's buffer whenever a
// reply is owed — in step nothing else can wait there, and an empty read costs a 1 ms latency
// period), and after a write the first packets to come go to the owed writes, never the new one. When one packet came for two writes (a lost or a late reply:
// the host cannot tell), the next exchange listens one reply timeout before it writes. A run of
// consecutive replies each held until the next write looks exactly like a lost one followed by
// normal replies; in that case alone one reply can be taken one exchange late.
// Bootloader: a USB (SIO) reset before each attempt, and a pause of baud_settle after every
// baud change before the purge (the stray NUL), on the link's time (FtdiLink::wait_us).
//
// Recovery while the loop runs (falcon_recovery.cpp), as the Meca500's:
//   a link fault moves the device to `error`; maintain() then reconnects — reopen, normal
//               mode, firmware check — with a back-off of reconnect_min doubling to
//               reconnect_max, attempts unlimited, then → inactive. Threaded: the attempts run
//               on the device's own thread (open and the firmware check block for tens of ms)
//               and maintain() only looks at atomics; external_io: inline, one bounded step per
//               call (the simulated link answers at once; one 200 µs firmware probe per call).
//               A Falcon that answers without firmware (it lost power) is said so and retried;
//               the firmware is loaded only by configure() (cleanup, configure), never here
//   request_activation (operator) from inactive: the I/O starts with the LED red; when all
//               three arms report homed (the grip pulled out, pushed in) → active. No timeout:
//               recovery_text() says what the operator has to do
// Stuck encoders are not a link fault: that error stays until cleanup.
#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hal/clock.hpp"
#include "hal/falcon/ftdi_link.hpp"
#include "hal/haptic_device.hpp"
#include "hal/triple_buffer.hpp"
#include "src/falcon/kinematics.hpp"
#include "src/falcon/packet.hpp"

namespace pcnl::hal::falcon {

struct FalconOptions {
  std::string firmware_path;  ///< the user's nVent image; required only if not loaded
  int load_attempts = 10;
  double homing_timeout = 60.0;  ///< [s] for activate()
  double reply_timeout = 0.005;  ///< [s] resend after
  double link_timeout = 0.100;   ///< [s] no valid reply: fault
  double stuck_timeout = 0.5;    ///< [s] force > stuck_force but encoders frozen: fault
  double stuck_force = 2.0;      ///< [N]
  double baud_settle = 0.005;    ///< [s] pause after every baud change, before the purge (spec §12)
  pcnl::falcon::ForceToCommand force{};
  /// Stamps and the link/stuck timeouts on this clock (null: CLOCK_MONOTONIC).
  const Clock* clock = nullptr;
  /// No I/O thread: the owner calls service() once per cycle (a simulated box on a virtual
  /// clock steps the device with its world). activate() then cycles until homed, calling
  /// `homing_wait` between cycles (at most homing_timeout / 1 ms cycles).
  bool external_io = false;
  std::function<void()> homing_wait;
  double reconnect_min = 0.2;  ///< [s] back-off after the first failed reconnect
  double reconnect_max = 2.0;  ///< [s] the back-off doubles up to this
};

struct FalconCounters {
  std::uint64_t loops = 0, resends = 0, bad_bytes = 0, fk_failures = 0;
  std::uint64_t stale_bytes = 0;         ///< read and discarded as answering an earlier write
  std::uint64_t late_replies = 0;        ///< whole replies among them (each a late reply, never used)
  std::uint64_t reconnect_attempts = 0;  ///< by maintain() since the last link fault
};

class FalconDevice final : public HapticDevice {
 public:
  FalconDevice(std::shared_ptr<FtdiLink> link, FalconOptions opt = {});
  ~FalconDevice() override;

  ReadStatus read(HapticSample& out) noexcept override;
  WriteStatus write(const HapticCommand& cmd) noexcept override;
  /// The fatal path: zero torque from now on. The I/O thread sends it on its next cycle (waited
  /// for up to 5 ms); without one (external I/O) or if it does not answer, the zero-torque
  /// packet goes out directly on the link.
  void panic_stop() noexcept override;
  /// Reconnects after a link fault, advances a requested activation (see the top). Never blocks.
  void maintain() noexcept override;
  /// From inactive: the I/O starts (LED red) and maintain() waits for homing; ok or invalid_state.
  HalStatus request_activation() noexcept override;
  /// "reconnecting: attempt 3, next in 0.8 s", "homing: pull the grip all the way out, then
  /// push it straight in", after a reconnect what `activate` does; "" otherwise.
  const char* recovery_text() const noexcept override;
  const char* last_error() const noexcept override {
    // The I/O thread reports its faults as a code: no string is shared across threads.
    switch (fault_reason_.load()) {
      case kLinkFault: return "the Falcon stopped answering (100 ms without a valid reply)";
      case kStuck: return "the Falcon's encoders stopped changing under force (stuck)";
      case kNoFirmware: return kFirmwareLost;
      default: return why_.c_str();
    }
  }
  FalconCounters counters() const;
  /// With external_io: one I/O cycle (command out, status in, sample published). Does nothing
  /// when not running or after a fault.
  void service() noexcept;
  bool firmware_was_loaded() const { return loaded_firmware_; }

  static constexpr const char* kFirmwareLost =
      "the Falcon answers but has lost its firmware (it lost power): it needs your firmware image, which only configure "
      "loads (cleanup, then configure; pcnld does at start-up)";

 protected:
  bool on_configure() override;
  bool on_activate() override;
  bool on_deactivate() override;
  void on_cleanup() override;

 private:
  bool set_baud(int baud);  ///< then the settling pause
  bool purge();             ///< the link's, and forgets the replies owed
  bool normal_mode();
  bool has_firmware();
  bool bootloader_handshake();
  bool upload(const std::vector<std::uint8_t>& image);
  bool load_firmware();
  void drain(int listen_us) noexcept;
  bool exchange(const pcnl::falcon::Command& c, pcnl::falcon::Status& s, int timeout_us);
  struct Loop {
    pcnl::falcon::Vec3 p{0, 0, 0.125};
    bool have_p = false, homed_before = false;
    std::int64_t last_valid = 0, stuck_since = -1;
    std::array<std::int16_t, 3> last_enc{};
    kin::Vec3 force = kin::Vec3::Zero();
  };
  /// The device's own thread: the I/O loop; after a link fault, the reconnect attempts
  /// (once maintain() asks), then parked until an activation is requested, and again.
  void thread_main();
  /// One cycle of the I/O loop; false when the link has faulted (the loop ends).
  bool cycle(Loop& l);
  void stop_thread();
  std::int64_t now() const noexcept;
  /// Drops the last sample (and one published but not taken): no I/O may be running.
  void forget_sample() noexcept;

  // ---- recovery (falcon_recovery.cpp)
  enum Reason : int { kNone = 0, kLinkFault = 1, kStuck = 2, kNoFirmware = 3 };
  enum class Recovery : std::uint8_t { idle, backoff, checking, reconnected, homing };
  /// Closes, reopens and sets the normal mode; false when the link is not there.
  bool reopen();
  /// After a failed attempt: the next one after the doubled back-off.
  void retry_later(int reason) noexcept;
  /// The attempt succeeded: no fault, waiting for the operator's activation.
  void reconnected() noexcept;
  /// Threaded: the reconnect attempts, blocking, on the device's thread; false when stopped.
  bool reconnect_on_thread();
  /// external_io: one bounded step of the reconnect, inline in maintain().
  void reconnect_step() noexcept;

  struct State {
    HapticSample sample{};
    bool fault = false;
  };
  std::shared_ptr<FtdiLink> link_;
  FalconOptions opt_;
  std::string why_;
  bool loaded_firmware_ = false;
  std::thread io_;
  std::atomic<bool> run_{false};       ///< the I/O cycles run (samples flow, writes are taken)
  std::atomic<bool> alive_{false};     ///< the device's thread may live on (stop_thread clears it)
  std::atomic<bool> io_homed_{false};  ///< the last cycle saw all three arms homed
  std::atomic<Recovery> rec_{Recovery::idle};
  std::atomic<int> attempt_{0}, probes_{0};
  std::atomic<std::int64_t> next_try_ns_{0};
  double backoff_s_ = 0;  // written by whoever runs the attempts (one thread at a time)
  std::string open_why_;  // open()'s reason, reserved: maintain() does not allocate for it
  mutable std::array<char, 224> text_{};
  std::atomic<bool> fault_{false};
  std::atomic<bool> panic_{false}, panic_sent_{false};  ///< the fatal path: zero torque; the I/O cycle sent it
  std::atomic<int> fault_reason_{0};
  TripleBuffer<State> state_;
  TripleBuffer<kin::Vec3> force_;
  State last_{};
  Loop ext_{};
  std::atomic<std::uint64_t> loops_{0}, resends_{0}, bad_{0}, fk_fail_{0}, stale_{0}, late_{0};
  std::uint8_t rx_[64]{};
  pcnl::falcon::PacketReader reader_;  // bytes of the link not yet a whole packet
  int owed_ = 0;                       // writes sent whose replies have not come (in order)
  bool unsure_ = false;                // a packet taken for an earlier write may have been ours
};

}  // namespace pcnl::hal::falcon
