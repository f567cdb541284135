// The CAN safety I/O node (specs/can-safety-node.md): the tick reads the decoded, validated
// TPDO1 state (e-stop chain, enabling pedal, tool sensor) with the stamps of the last valid
// TPDO1 and heartbeat, and writes the host command (enable request, fault acknowledge). The
// SocketCAN backend decodes and checks frames (CRC, counter, DLC); this interface only carries
// what they mean. The scripted fake for callers' unit tests is hal/fake/fake_safety_node.hpp.
#pragma once

#include <cstdint>

#include "hal/device.hpp"

namespace pcnl::hal {

struct SafetyNodeSample {
  std::int64_t stamp_ns = 0;            ///< [ns] monotonic, last valid fresh TPDO1
  std::int64_t heartbeat_stamp_ns = 0;  ///< [ns] monotonic, last node heartbeat
  bool operational = false;             ///< heartbeat state 0x05
  bool estop_ok = false;                ///< ESTOP_OK: both channels closed, no discrepancy
  bool estop_discrepancy = false;
  bool power_feedback = false;  ///< robot power contactor closed
  bool pedal_enable = false;    ///< PEDAL_ENABLE (dead-man in the middle position)
  bool pedal_panic = false;     ///< pressed through to position 3
  bool tool_present = false;
  bool tool_sensor_ok = false;
  bool tool_limit = false;     ///< tool force beyond the node's threshold
  double tool_force = 0.0;     ///< [N] axial, NaN when no value
  bool fault_latched = false;  ///< FAULT_LATCHED in the node
};

struct SafetyNodeCommand {
  bool enable_request = false;  ///< HOST_ENABLE_REQUEST
  bool fault_ack = false;       ///< FAULT_ACK (acts on its rising edge in the node)
};

class SafetyNode : public Device {
 public:
  DeviceId id() const noexcept final { return DeviceId::safety_node; }
  /// The newest decoded state: ok, no_new_sample, disconnected or error. Never blocks.
  virtual ReadStatus read(SafetyNodeSample& out) noexcept = 0;
  /// ok, dropped, disconnected or error. Never blocks.
  virtual WriteStatus write(const SafetyNodeCommand& cmd) noexcept = 0;
};

}  // namespace pcnl::hal
