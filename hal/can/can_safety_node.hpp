// The CAN safety node backend (specs/can-safety-node.md §7–8) on any CanBus, with an injectable
// clock for its timeouts.
//
//   configure  opens the bus (filters: node heartbeat, TPDO1, EMCY)
//   activate   NMT start; from then on the host heartbeat says operational
//   deactivate host heartbeat says stopped, enable request off
//   read()     drains the bus: heartbeats (state, boot-up = node restarted), TPDO1 with every
//              validity rule (DLC, CRC, stale counter → not fresh, counter jumps counted,
//              consistency), EMCY, controller error frames. disconnected when the bus is down,
//              no heartbeat within 1 s of opening, or none for 60 ms; error when the node
//              restarted mid-run or its bits are inconsistent (a host FAULT). The interlocks
//              watch the TPDO1 age themselves (stamp_ns).
//   write()    host heartbeat every 20 ms, RPDO1 every 10 ms (enable request, and a requested
//              FAULT_ACK held until one RPDO1 has carried it); a full TX queue drops and counts.
#pragma once

#include <atomic>

#include <memory>
#include <string>

#include "hal/can/can_bus.hpp"
#include "hal/clock.hpp"
#include "hal/safety_node.hpp"
#include "src/can/safety_protocol.hpp"

namespace pcnl::hal::can {

struct NodeTimeouts {
  std::int64_t heartbeat_ns = 60'000'000;  ///< 3 × 20 ms
  std::int64_t first_heartbeat_ns = 1'000'000'000;
  std::int64_t host_heartbeat_period_ns = 20'000'000;
  std::int64_t rpdo_period_ns = 10'000'000;
};

struct NodeCounters {
  std::uint32_t crc_errors = 0, wrong_dlc = 0, stale = 0, lost = 0, inconsistent = 0;
  std::uint32_t tx_dropped = 0, error_frames = 0, emcy = 0;
  std::uint16_t last_emcy_code = 0;
  std::uint8_t last_emcy_fault = 0;
};

class CanSafetyNode final : public SafetyNode {
 public:
  CanSafetyNode(std::unique_ptr<CanBus> bus, const Clock& clock, pcnl::can::NodeIds ids = {}, NodeTimeouts t = {});

  ReadStatus read(SafetyNodeSample& out) noexcept override;
  WriteStatus write(const SafetyNodeCommand& cmd) noexcept override;
  const char* last_error() const noexcept override { return why_.c_str(); }
  /// The fatal path: RPDO1 with the enable request off, then the host heartbeat "stopped"
  /// (0x04), each one send() on the bus; write() sends nothing after it.
  void panic_stop() noexcept override;
  const NodeCounters& counters() const { return counters_; }

 protected:
  bool on_configure() override;
  bool on_activate() override;
  bool on_deactivate() override;
  void on_cleanup() override;

 private:
  void handle(const pcnl::can::Frame& f, std::int64_t now) noexcept;

  std::unique_ptr<CanBus> bus_;
  const Clock& clock_;
  pcnl::can::NodeIds ids_;
  NodeTimeouts t_;
  NodeCounters counters_;
  std::string why_;
  bool bus_up_ = false;
  std::int64_t opened_ns_ = 0, hb_ns_ = 0, tpdo_ns_ = 0, next_hb_ = 0, next_rpdo_ = 0;
  std::uint8_t hb_state_ = 0xFF;
  bool bus_off_ = false;
  bool seen_hb_ = false, seen_tpdo_ = false, fresh_ = false, restarted_ = false, inconsistent_ = false;
  pcnl::can::SafetyStatus status_{};
  bool ack_pending_ = false, last_ack_in_ = false;
  std::uint8_t rpdo_counter_ = 0;
  std::atomic<bool> panicked_{false};
};

}  // namespace pcnl::hal::can
