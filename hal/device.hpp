// The lifecycle every device of the hardware abstraction layer shares (ros2_control's:
// configure → activate ⇄ deactivate → cleanup, plus error) and the small statuses of the tick's
// read() and write(). The lifecycle calls may block (firmware load, homing, TCP connect) and run
// outside the tick; read() and write() never block, allocate or throw.
//
//   unconfigured ──configure──► inactive ──activate──► active
//        ▲                        │  ▲                    │
//        └───────cleanup──────────┘  └────deactivate──────┘
//   any failure ──► error ──cleanup──► unconfigured
//
// No OS header here: backends beside this file own sockets, USB and CAN.
#pragma once

#include <cstdint>

namespace pcnl::hal {

enum class Lifecycle : std::uint8_t { unconfigured, inactive, active, error };

/// What a lifecycle call returns.
enum class HalStatus : std::uint8_t {
  ok,
  failed,         ///< the backend tried and failed; the device is now in `error`
  invalid_state,  ///< the call is not allowed from the current lifecycle state; nothing changed
  not_supported,  ///< this backend lacks the feature (contract tests skip the case)
};

/// What read() returns: the sample is only meaningful for `ok` and `no_new_sample`.
enum class ReadStatus : std::uint8_t {
  ok,             ///< a new sample since the last read
  no_new_sample,  ///< the previous sample again; its stamp says how old it is
  disconnected,   ///< the link is down; the sample is unchanged
  error,          ///< the device reports an error; see last_error()
};

/// What write() returns.
enum class WriteStatus : std::uint8_t {
  ok,
  dropped,  ///< not sent (queue full, not active); the next tick's write follows
  disconnected,
  error,
};

const char* to_string(Lifecycle s) noexcept;
const char* to_string(HalStatus s) noexcept;
const char* to_string(ReadStatus s) noexcept;
const char* to_string(WriteStatus s) noexcept;

/// The devices of the box, for events and messages.
enum class DeviceId : std::uint8_t { haptic, arm, safety_node };
inline constexpr int kDeviceCount = 3;
const char* to_string(DeviceId d) noexcept;

/// The lifecycle half of every device interface. Subclasses implement the on_*() hooks; this
/// class enforces the allowed transitions so that no backend can get them wrong.
class Device {
 public:
  virtual ~Device() = default;

  /// unconfigured → inactive. Returns ok, failed or invalid_state.
  HalStatus configure();
  /// inactive → active (Falcon: firmware + homing; Meca500: activate + home). ok, failed, invalid_state.
  HalStatus activate();
  /// active → inactive (motion stopped, outputs safe). ok, failed, invalid_state.
  HalStatus deactivate();
  /// inactive or error → unconfigured (resources released). ok, invalid_state.
  HalStatus cleanup();

  // ---- recovery while the loop runs, and the fatal path
  /// Between ticks, on the loop thread: non-blocking, bounded upkeep — reconnecting a lost link
  /// with a bounded back-off, advancing a requested activation. Default: nothing to do.
  virtual void maintain() noexcept {}
  /// Starts bringing an inactive device (after an automatic reconnect) back to active without
  /// blocking the loop; maintain() advances it and the lifecycle becomes active when done (error
  /// when it fails; last_error() says why). Only on an explicit operator command (Meca500:
  /// activate and home only if it lost them). ok (started), invalid_state (not inactive),
  /// not_supported.
  virtual HalStatus request_activation() noexcept { return HalStatus::not_supported; }
  /// What the device's recovery is doing ("reconnecting: attempt 3, next in 2.0 s"); "" when idle.
  virtual const char* recovery_text() const noexcept { return ""; }
  /// The fatal path: the last bytes that put the device in its safe state (zero force, motion
  /// stopped, enable dropped). Async-signal-safe: only write()/send() on descriptors opened
  /// before, or atomics another thread of the backend acts on within a few ms; no locks, no
  /// allocation. Any thread, at most once; the loop may be dead. Default: nothing.
  virtual void panic_stop() noexcept {}

  Lifecycle lifecycle() const noexcept { return state_; }
  /// Human-readable reason of the last failure ("" if none); stays valid until the next call.
  virtual const char* last_error() const noexcept = 0;
  virtual DeviceId id() const noexcept = 0;

 protected:
  virtual bool on_configure() = 0;
  virtual bool on_activate() = 0;
  virtual bool on_deactivate() = 0;
  virtual void on_cleanup() = 0;
  /// A backend that detects a fault in read()/write() moves itself to `error`.
  void enter_error() noexcept { state_ = Lifecycle::error; }
  /// A backend's non-blocking recovery (maintain()) finished: error or unconfigured → inactive
  /// (reconnected), or inactive → active (re-activated). Other moves are ignored.
  void recovered(Lifecycle to) noexcept {
    const bool reconnected = to == Lifecycle::inactive && (state_ == Lifecycle::error || state_ == Lifecycle::unconfigured);
    const bool reactivated = to == Lifecycle::active && state_ == Lifecycle::inactive;
    if (reconnected || reactivated) state_ = to;
  }

 private:
  Lifecycle state_ = Lifecycle::unconfigured;
};

}  // namespace pcnl::hal
