// A faithful simulated safety node (specs/can-safety-node.md §9.1): boot-up and heartbeats,
// NMT, TPDO1 every 10 ms and on input change (≥ 2 ms apart) with counter and CRC, the host
// watch (heartbeat consumer 60 ms from the first host heartbeat, RPDO1 deadline 30 ms), the
// enable output, latched faults with EMCY, discrepancy latching, and fault injection. Pure:
// frames in, frames out, time from the caller.
#pragma once

#include <cstdint>
#include <vector>

#include "src/can/safety_protocol.hpp"

namespace pcnl::can {

struct NodeInputs {
  bool estop_a = true, estop_b = true;  ///< contacts closed (not pressed)
  bool pedal_a = true, pedal_b = true;  ///< middle position
  bool pedal_panic = false;
  bool power_feedback = true;
  bool reset_button = false;
  bool tool_present = true, tool_ok = true;
  double tool_force = 0.0;  ///< [N]
};

struct NodeFaults {
  bool no_heartbeat = false;  ///< stop sending heartbeats
  bool no_tpdo = false;       ///< stop TPDO1 while heartbeats go on
  bool freeze_counter = false;
  bool bad_crc = false;
  bool wrong_dlc = false;
  bool wrong_id = false;       ///< TPDO1 on COB-ID + 1
  int counter_jump = 0;        ///< add this to the next counter once
  bool stuck_pedal = false;    ///< pedal channels keep their value whatever the inputs say
  bool bus_off = false;        ///< the controller goes bus-off: one error frame, then silence
  bool bus_restarted = false;  ///< recovery: one "restarted" error frame, then normal again
};

class SimNode {
 public:
  explicit SimNode(NodeIds ids = {}) : ids_(ids) {}

  /// Power-on at `now_ns`: boot-up frame, then pre-operational.
  void power_on(std::int64_t now_ns, std::vector<Frame>& out);
  /// Reboots (boot-up mid-run), as after a brown-out.
  void reboot(std::int64_t now_ns, std::vector<Frame>& out) { power_on(now_ns, out); }
  void on_frame(const Frame& f, std::int64_t now_ns, std::vector<Frame>& out);
  /// Periodic work up to now_ns (heartbeats, TPDO1, watches, debounce).
  void step(std::int64_t now_ns, std::vector<Frame>& out);

  NodeInputs inputs;
  NodeFaults faults;
  /// The host watches (spec: heartbeat consumer 60 ms, RPDO1 deadline 30 ms). A simulated box on
  /// a host without real-time guarantees may lengthen them (config: loop.stall_tolerance_ms).
  std::int64_t host_heartbeat_timeout_ns = 60'000'000;
  std::int64_t rpdo_deadline_ns = 30'000'000;
  std::uint8_t nmt_state() const { return state_; }
  bool enable_output() const { return enable_out_; }
  bool fault_latched() const { return latched_ != 0; }

 private:
  SafetyStatus status(std::int64_t now_ns) const;
  void send_tpdo(std::int64_t now_ns, std::vector<Frame>& out);
  void raise(std::uint8_t id, std::uint16_t code, std::uint8_t reg, std::int64_t now_ns, std::vector<Frame>& out);

  NodeIds ids_;
  std::uint8_t state_ = kBootUp;
  bool powered_ = false;
  std::int64_t next_hb_ = 0, next_tpdo_ = 0, last_tpdo_ = 0;
  std::int64_t host_hb_seen_ = -1, rpdo_seen_ = -1;
  bool host_ready_ = false, host_enable_ = false, last_ack_ = false;
  std::uint32_t latched_ = 0;  // bit per fault id (0x01 heartbeat, 0x02 deadline, 0x10 e-stop discrepancy)
  std::uint8_t counter_ = 0;
  bool enable_out_ = false;
  std::uint8_t last_inputs_[3] = {0, 0, 0};
  bool pedal_a_ = true, pedal_b_ = true;
  std::int64_t estop_disc_since_ = -1;
  bool estop_disc_ = false;
  bool bus_off_sent_ = false;
};

}  // namespace pcnl::can
