#include "src/can/sim_node.hpp"

#include <cmath>

namespace pcnl::can {

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

void SimNode::power_on(std::int64_t now, std::vector<Frame>& out) {
  powered_ = true;
  state_ = kPreOperational;
  counter_ = 0;
  latched_ = 0;
  host_hb_seen_ = rpdo_seen_ = -1;
  host_ready_ = host_enable_ = enable_out_ = false;
  out.push_back(encode_heartbeat(ids_.node_heartbeat(), kBootUp));
  next_hb_ = now + 20 * kMs;
  next_tpdo_ = now;
}

SafetyStatus SimNode::status(std::int64_t) const {
  SafetyStatus s;
  s.estop_ch_a = inputs.estop_a, s.estop_ch_b = inputs.estop_b;
  s.estop_discrepancy = estop_disc_;
  s.estop_ok = s.estop_ch_a && s.estop_ch_b && !s.estop_discrepancy;
  s.power_feedback = inputs.power_feedback && enable_out_;
  s.node_enable_out = enable_out_;
  s.reset_button = inputs.reset_button;
  s.pedal_ch_a = pedal_a_, s.pedal_ch_b = pedal_b_;
  s.pedal_panic = inputs.pedal_panic;
  s.pedal_enable = pedal_a_ && pedal_b_ && !inputs.pedal_panic;
  s.tool_present = inputs.tool_present, s.tool_sensor_ok = inputs.tool_ok;
  s.tool_value_valid = inputs.tool_present && inputs.tool_ok;
  s.tool_raw =
      s.tool_value_valid ? static_cast<std::int16_t>(std::lround(inputs.tool_force * 100)) : static_cast<std::int16_t>(0x8000);
  s.host_hb_ok = host_ready_;
  s.host_cmd_ok = rpdo_seen_ >= 0;
  s.fault_latched = latched_ != 0;
  s.self_test_ok = true;
  s.counter = counter_;
  return s;
}

void SimNode::send_tpdo(std::int64_t now, std::vector<Frame>& out) {
  if (faults.no_tpdo) return;
  if (faults.counter_jump) counter_ = static_cast<std::uint8_t>(counter_ + faults.counter_jump), faults.counter_jump = 0;
  Frame f = encode_tpdo1(ids_, status(now));
  if (faults.bad_crc) f.data[7] ^= 0x5A;
  if (faults.wrong_dlc) f.len = 7;
  if (faults.wrong_id) f.id += 1;
  out.push_back(f);
  if (!faults.freeze_counter) ++counter_;
  last_tpdo_ = now;
  next_tpdo_ = now + 10 * kMs;
}

void SimNode::raise(std::uint8_t id, std::uint16_t code, std::uint8_t reg, std::int64_t now, std::vector<Frame>& out) {
  const std::uint32_t bitv = id == 0x10 ? (1u << 4) : (1u << id);
  if (latched_ & bitv) return;
  latched_ |= bitv;
  const SafetyStatus s = status(now);
  const Frame t = encode_tpdo1(ids_, s);
  out.push_back(encode_emcy(ids_, Emcy{code, reg, id, t.data[0], t.data[1], t.data[5]}));
}

void SimNode::on_frame(const Frame& f, std::int64_t now, std::vector<Frame>& out) {
  if (!powered_) return;
  if (f.id == 0x000 && f.len == 2 && (f.data[1] == 0 || f.data[1] == ids_.node)) {
    switch (f.data[0]) {
      case kStart:
        state_ = kOperational;
        next_tpdo_ = now;
        break;
      case kStop: state_ = kStopped; break;
      case kEnterPreOp: state_ = kPreOperational; break;
      case kResetNode:
      case kResetComm: power_on(now, out); break;
    }
    return;
  }
  if (f.id == ids_.host_heartbeat() && f.len == 1) {
    host_hb_seen_ = now;
    host_ready_ = f.data[0] == kOperational;
    return;
  }
  if (f.id == ids_.rpdo1() && state_ == kOperational) {
    HostCommand c;
    if (decode_rpdo1(ids_, f, c) != DecodeStatus::ok) return;
    rpdo_seen_ = now;
    host_enable_ = c.enable_request;
    if (c.fault_ack && !last_ack_) {
      // Clears only faults whose cause is gone.
      if (host_ready_) latched_ &= ~((1u << 1) | (1u << 2));
      if (!estop_disc_) latched_ &= ~(1u << 4);
    }
    last_ack_ = c.fault_ack;
  }
}

void SimNode::step(std::int64_t now, std::vector<Frame>& out) {
  if (!powered_) return;
  if (faults.bus_restarted) {
    Frame e;
    e.id = kErrFlag | kErrRestarted;
    e.len = 8;
    out.push_back(e);
    faults.bus_restarted = faults.bus_off = false;
    bus_off_sent_ = false;
  }
  if (faults.bus_off) {
    if (!bus_off_sent_) {
      Frame e;
      e.id = kErrFlag | kErrBusOff;
      e.len = 8;
      out.push_back(e);
      bus_off_sent_ = true;
    }
    return;  // bus-off: nothing goes out
  }
  if (!faults.stuck_pedal) pedal_a_ = inputs.pedal_a, pedal_b_ = inputs.pedal_b;
  // E-stop discrepancy: A ≠ B for more than 100 ms latches until both open, then close.
  if (inputs.estop_a != inputs.estop_b) {
    if (estop_disc_since_ < 0) estop_disc_since_ = now;
    if (now - estop_disc_since_ > 100 * kMs && !estop_disc_) {
      estop_disc_ = true;
      raise(0x10, 0xFF10, 0x81, now, out);
    }
  } else {
    estop_disc_since_ = -1;
    if (!inputs.estop_a && !inputs.estop_b) estop_disc_ = false;  // both open: the release sequence
  }
  // Host watches, from the first heartbeat / RPDO1 on.
  if (host_hb_seen_ >= 0 && now - host_hb_seen_ > host_heartbeat_timeout_ns) {
    host_ready_ = false;
    raise(0x01, 0x8130, 0x11, now, out);
  }
  if (state_ == kOperational && rpdo_seen_ >= 0 && now - rpdo_seen_ > rpdo_deadline_ns) raise(0x02, 0x8250, 0x11, now, out);
  const SafetyStatus s = status(now);
  enable_out_ = state_ == kOperational && host_ready_ && s.host_cmd_ok && host_enable_ && s.estop_ok && latched_ == 0;
  if (!faults.no_heartbeat && now >= next_hb_) {
    out.push_back(encode_heartbeat(ids_.node_heartbeat(), state_));
    next_hb_ = now + 20 * kMs;
  }
  if (state_ == kOperational) {
    const Frame probe = encode_tpdo1(ids_, status(now));
    const bool changed = probe.data[0] != last_inputs_[0] || probe.data[1] != last_inputs_[1] || probe.data[2] != last_inputs_[2];
    if (now >= next_tpdo_ || (changed && now - last_tpdo_ >= 2 * kMs)) {
      last_inputs_[0] = probe.data[0], last_inputs_[1] = probe.data[1], last_inputs_[2] = probe.data[2];
      send_tpdo(now, out);
    }
  }
}

}  // namespace pcnl::can
