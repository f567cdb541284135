#include "src/can/safety_protocol.hpp"

namespace pcnl::can {

std::uint8_t crc8_j1850(const std::uint8_t* p, std::size_t n) noexcept {
  std::uint8_t crc = 0xFF;
  for (std::size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int b = 0; b < 8; ++b)
      crc = (crc & 0x80) ? static_cast<std::uint8_t>((crc << 1) ^ 0x1D) : static_cast<std::uint8_t>(crc << 1);
  }
  return static_cast<std::uint8_t>(crc ^ 0xFF);
}

std::uint8_t frame_crc(std::uint32_t cob_id, const std::uint8_t* payload, std::size_t n) noexcept {
  std::uint8_t buf[10] = {static_cast<std::uint8_t>(cob_id & 0xFF), static_cast<std::uint8_t>((cob_id >> 8) & 0xFF)};
  for (std::size_t i = 0; i < n && i < 8; ++i) buf[2 + i] = payload[i];
  return crc8_j1850(buf, 2 + (n < 8 ? n : 8));
}

namespace {
constexpr std::uint8_t bit(bool v, int b) { return v ? static_cast<std::uint8_t>(1u << b) : 0; }
constexpr bool on(std::uint8_t byte, int b) { return (byte >> b) & 1u; }
}  // namespace

Frame encode_tpdo1(const NodeIds& ids, const SafetyStatus& s) noexcept {
  Frame f;
  f.id = ids.tpdo1();
  f.len = 8;
  f.data[0] = bit(s.estop_ch_a, 0) | bit(s.estop_ch_b, 1) | bit(s.estop_ok, 2) | bit(s.estop_discrepancy, 3) |
              bit(s.power_feedback, 4) | bit(s.node_enable_out, 5) | bit(s.reset_button, 6);
  f.data[1] =
      bit(s.pedal_ch_a, 0) | bit(s.pedal_ch_b, 1) | bit(s.pedal_enable, 2) | bit(s.pedal_panic, 3) | bit(s.pedal_discrepancy, 4);
  f.data[2] = bit(s.tool_present, 0) | bit(s.tool_sensor_ok, 1) | bit(s.tool_limit, 2) | bit(s.tool_value_valid, 3);
  const auto raw = static_cast<std::uint16_t>(s.tool_raw);
  f.data[3] = static_cast<std::uint8_t>(raw & 0xFF);
  f.data[4] = static_cast<std::uint8_t>(raw >> 8);
  f.data[5] = bit(s.host_hb_ok, 0) | bit(s.host_cmd_ok, 1) | bit(s.fault_latched, 2) | bit(s.self_test_ok, 3);
  f.data[6] = s.counter;
  f.data[7] = frame_crc(f.id, f.data.data(), 7);
  return f;
}

DecodeStatus decode_tpdo1(const NodeIds& ids, const Frame& f, SafetyStatus& out) noexcept {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag | kSffMask)) != ids.tpdo1()) return DecodeStatus::wrong_id;
  if (f.len != 8) return DecodeStatus::wrong_dlc;
  if (frame_crc(f.id, f.data.data(), 7) != f.data[7]) return DecodeStatus::bad_crc;
  SafetyStatus s;
  const std::uint8_t b0 = f.data[0], b1 = f.data[1], b2 = f.data[2], b5 = f.data[5];
  s.estop_ch_a = on(b0, 0), s.estop_ch_b = on(b0, 1), s.estop_ok = on(b0, 2), s.estop_discrepancy = on(b0, 3);
  s.power_feedback = on(b0, 4), s.node_enable_out = on(b0, 5), s.reset_button = on(b0, 6);
  s.pedal_ch_a = on(b1, 0), s.pedal_ch_b = on(b1, 1), s.pedal_enable = on(b1, 2), s.pedal_panic = on(b1, 3);
  s.pedal_discrepancy = on(b1, 4);
  s.tool_present = on(b2, 0), s.tool_sensor_ok = on(b2, 1), s.tool_limit = on(b2, 2), s.tool_value_valid = on(b2, 3);
  s.tool_raw = static_cast<std::int16_t>(f.data[3] | (f.data[4] << 8));
  s.host_hb_ok = on(b5, 0), s.host_cmd_ok = on(b5, 1), s.fault_latched = on(b5, 2), s.self_test_ok = on(b5, 3);
  s.counter = f.data[6];
  // The host recomputes what the node claims (spec §7, frame validity).
  if (s.estop_ok != (s.estop_ch_a && s.estop_ch_b && !s.estop_discrepancy)) return DecodeStatus::inconsistent;
  if (s.pedal_enable && !(s.pedal_ch_a && s.pedal_ch_b)) return DecodeStatus::inconsistent;
  out = s;
  return DecodeStatus::ok;
}

Frame encode_rpdo1(const NodeIds& ids, const HostCommand& c) noexcept {
  Frame f;
  f.id = ids.rpdo1();
  f.len = 4;
  f.data[0] = bit(c.enable_request, 0) | bit(c.fault_ack, 1);
  f.data[1] = 0;
  f.data[2] = c.counter;
  f.data[3] = frame_crc(f.id, f.data.data(), 3);
  return f;
}

DecodeStatus decode_rpdo1(const NodeIds& ids, const Frame& f, HostCommand& out) noexcept {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag | kSffMask)) != ids.rpdo1()) return DecodeStatus::wrong_id;
  if (f.len != 4) return DecodeStatus::wrong_dlc;
  if (frame_crc(f.id, f.data.data(), 3) != f.data[3]) return DecodeStatus::bad_crc;
  out.enable_request = on(f.data[0], 0);
  out.fault_ack = on(f.data[0], 1);
  out.counter = f.data[2];
  return DecodeStatus::ok;
}

Frame encode_heartbeat(std::uint32_t cob_id, std::uint8_t state) noexcept {
  Frame f;
  f.id = cob_id;
  f.len = 1;
  f.data[0] = state;
  return f;
}

Frame encode_nmt(std::uint8_t command, std::uint8_t node) noexcept {
  Frame f;
  f.id = 0x000;
  f.len = 2;
  f.data[0] = command;
  f.data[1] = node;
  return f;
}

Frame encode_emcy(const NodeIds& ids, const Emcy& e) noexcept {
  Frame f;
  f.id = ids.emcy();
  f.len = 8;
  f.data = {static_cast<std::uint8_t>(e.error_code & 0xFF),
            static_cast<std::uint8_t>(e.error_code >> 8),
            e.error_register,
            e.fault_id,
            e.byte0,
            e.byte1,
            e.byte5,
            0};
  return f;
}

bool decode_emcy(const NodeIds& ids, const Frame& f, Emcy& out) noexcept {
  if ((f.id & (kEffFlag | kRtrFlag | kErrFlag | kSffMask)) != ids.emcy() || f.len != 8) return false;
  out.error_code = static_cast<std::uint16_t>(f.data[0] | (f.data[1] << 8));
  out.error_register = f.data[2];
  out.fault_id = f.data[3];
  out.byte0 = f.data[4], out.byte1 = f.data[5], out.byte5 = f.data[6];
  return true;
}

}  // namespace pcnl::can
