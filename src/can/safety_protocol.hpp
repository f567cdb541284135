// The CAN safety I/O node's frames (specs/can-safety-node.md): CRC-8/SAE-J1850, TPDO1 (e-stop,
// pedal, tool sensor, node status, counter, CRC), RPDO1 (host command), heartbeats, NMT and
// EMCY. Pure encoding and decoding; the timing and validity rules live in the host monitor.
#pragma once

#include <cstddef>
#include <cstdint>

#include "src/can/frame.hpp"

namespace pcnl::can {

struct NodeIds {
  std::uint8_t node = 0x10;
  std::uint8_t host = 0x01;
  std::uint32_t tpdo1() const { return 0x180u + node; }
  std::uint32_t rpdo1() const { return 0x200u + node; }
  std::uint32_t emcy() const { return 0x080u + node; }
  std::uint32_t node_heartbeat() const { return 0x700u + node; }
  std::uint32_t host_heartbeat() const { return 0x700u + host; }
};

enum NmtState : std::uint8_t { kBootUp = 0x00, kStopped = 0x04, kOperational = 0x05, kPreOperational = 0x7F };
enum NmtCommand : std::uint8_t { kStart = 0x01, kStop = 0x02, kEnterPreOp = 0x80, kResetNode = 0x81, kResetComm = 0x82 };

/// CRC-8/SAE-J1850: poly 0x1D, init 0xFF, no reflection, xorout 0xFF ("123456789" → 0x4B).
std::uint8_t crc8_j1850(const std::uint8_t* p, std::size_t n) noexcept;
/// The protocol's CRC over [COB-ID low, COB-ID high, payload bytes].
std::uint8_t frame_crc(std::uint32_t cob_id, const std::uint8_t* payload, std::size_t n) noexcept;

/// TPDO1, decoded. Bit names as in spec §4.
struct SafetyStatus {
  // byte 0
  bool estop_ch_a = false, estop_ch_b = false, estop_ok = false, estop_discrepancy = false;
  bool power_feedback = false, node_enable_out = false, reset_button = false;
  // byte 1
  bool pedal_ch_a = false, pedal_ch_b = false, pedal_enable = false, pedal_panic = false, pedal_discrepancy = false;
  // byte 2
  bool tool_present = false, tool_sensor_ok = false, tool_limit = false, tool_value_valid = false;
  std::int16_t tool_raw = static_cast<std::int16_t>(0x8000);  ///< 0.01 N per count; 0x8000 = no value
  // byte 5
  bool host_hb_ok = false, host_cmd_ok = false, fault_latched = false, self_test_ok = false;
  std::uint8_t counter = 0;
};

enum class DecodeStatus : std::uint8_t { ok, wrong_id, wrong_dlc, bad_crc, inconsistent };

Frame encode_tpdo1(const NodeIds& ids, const SafetyStatus& s) noexcept;
/// Checks id, DLC and CRC, then the bits' consistency (ESTOP_OK ⇔ A∧B∧¬discrepancy,
/// PEDAL_ENABLE ⇒ A∧B); fills `out` only for ok.
DecodeStatus decode_tpdo1(const NodeIds& ids, const Frame& f, SafetyStatus& out) noexcept;

struct HostCommand {
  bool enable_request = false;
  bool fault_ack = false;
  std::uint8_t counter = 0;
};
Frame encode_rpdo1(const NodeIds& ids, const HostCommand& c) noexcept;
DecodeStatus decode_rpdo1(const NodeIds& ids, const Frame& f, HostCommand& out) noexcept;

Frame encode_heartbeat(std::uint32_t cob_id, std::uint8_t state) noexcept;
Frame encode_nmt(std::uint8_t command, std::uint8_t node) noexcept;

struct Emcy {
  std::uint16_t error_code = 0;
  std::uint8_t error_register = 0, fault_id = 0, byte0 = 0, byte1 = 0, byte5 = 0;
};
Frame encode_emcy(const NodeIds& ids, const Emcy& e) noexcept;
bool decode_emcy(const NodeIds& ids, const Frame& f, Emcy& out) noexcept;

}  // namespace pcnl::can
