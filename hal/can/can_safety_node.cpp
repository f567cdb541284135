#include "hal/can/can_safety_node.hpp"

#include <cmath>
#include <limits>

namespace pcnl::hal::can {

using pcnl::can::DecodeStatus;
using pcnl::can::Frame;

CanSafetyNode::CanSafetyNode(std::unique_ptr<CanBus> bus, const Clock& clock, pcnl::can::NodeIds ids, NodeTimeouts t)
    : bus_(std::move(bus)), clock_(clock), ids_(ids), t_(t) {}

bool CanSafetyNode::on_configure() {
  if (!bus_->open(why_)) return false;
  bus_up_ = true;
  opened_ns_ = clock_.now_ns();
  seen_hb_ = seen_tpdo_ = fresh_ = restarted_ = inconsistent_ = false;
  hb_state_ = 0xFF;
  counters_ = {};
  return true;
}

bool CanSafetyNode::on_activate() {
  restarted_ = false;
  inconsistent_ = false;
  if (bus_->write(pcnl::can::encode_nmt(pcnl::can::kStart, ids_.node)) < 0) {
    why_ = "the CAN bus is down";
    return false;
  }
  next_hb_ = next_rpdo_ = clock_.now_ns();
  return true;
}

bool CanSafetyNode::on_deactivate() {
  bus_->write(pcnl::can::encode_heartbeat(ids_.host_heartbeat(), pcnl::can::kStopped));
  bus_->write(pcnl::can::encode_rpdo1(ids_, {false, false, rpdo_counter_++}));
  return true;
}

void CanSafetyNode::on_cleanup() {
  bus_->close();
  bus_up_ = false;
}

void CanSafetyNode::handle(const Frame& f, std::int64_t now) noexcept {
  if (f.id & pcnl::can::kErrFlag) {
    ++counters_.error_frames;
    if (f.id & pcnl::can::kErrBusOff) bus_off_ = true;
    if (f.id & pcnl::can::kErrRestarted) bus_off_ = false;
    return;
  }
  const std::uint32_t id = f.id & pcnl::can::kSffMask;
  if (id == ids_.node_heartbeat() && f.len == 1) {
    if (f.data[0] == pcnl::can::kBootUp && seen_hb_ && lifecycle() == Lifecycle::active) restarted_ = true;
    hb_state_ = f.data[0];
    hb_ns_ = now;
    seen_hb_ = true;
    return;
  }
  if (id == ids_.tpdo1()) {
    pcnl::can::SafetyStatus s;
    switch (pcnl::can::decode_tpdo1(ids_, f, s)) {
      case DecodeStatus::ok: break;
      case DecodeStatus::wrong_dlc: ++counters_.wrong_dlc; return;
      case DecodeStatus::bad_crc: ++counters_.crc_errors; return;
      case DecodeStatus::inconsistent:
        ++counters_.inconsistent;
        inconsistent_ = true;
        return;
      case DecodeStatus::wrong_id: return;
    }
    if (seen_tpdo_ && s.counter == status_.counter) {  // stale: the timeout is not refreshed
      ++counters_.stale;
      return;
    }
    if (seen_tpdo_) {
      const int jump = (s.counter - status_.counter + 256) % 256;
      if (jump > 1) counters_.lost += static_cast<std::uint32_t>(jump - 1);
    }
    status_ = s;
    seen_tpdo_ = true;
    tpdo_ns_ = now;
    fresh_ = true;
    return;
  }
  pcnl::can::Emcy e;
  if (pcnl::can::decode_emcy(ids_, f, e)) {
    ++counters_.emcy;
    counters_.last_emcy_code = e.error_code;
    counters_.last_emcy_fault = e.fault_id;
  }
}

ReadStatus CanSafetyNode::read(SafetyNodeSample& out) noexcept {
  if (!bus_up_) return ReadStatus::disconnected;
  const std::int64_t now = clock_.now_ns();
  Frame f;
  for (int k = 0; k < 256; ++k) {  // bounded drain: 256 frames is 10× a tick's worth
    const int r = bus_->read(f);
    if (r < 0) {
      bus_up_ = false;
      why_ = "the CAN bus went down";
      enter_error();
      return ReadStatus::disconnected;
    }
    if (r == 0) break;
    handle(f, now);
  }
  out.stamp_ns = seen_tpdo_ ? tpdo_ns_ : 0;
  out.heartbeat_stamp_ns = seen_hb_ ? hb_ns_ : 0;
  out.operational = hb_state_ == pcnl::can::kOperational;
  out.estop_ok = status_.estop_ok;
  out.estop_discrepancy = status_.estop_discrepancy;
  out.power_feedback = status_.power_feedback;
  out.pedal_enable = status_.pedal_enable;
  out.pedal_panic = status_.pedal_panic;
  out.tool_present = status_.tool_present;
  out.tool_sensor_ok = status_.tool_sensor_ok;
  out.tool_limit = status_.tool_limit;
  out.tool_force = status_.tool_value_valid && status_.tool_raw != static_cast<std::int16_t>(0x8000)
                       ? status_.tool_raw * 0.01
                       : std::numeric_limits<double>::quiet_NaN();
  out.fault_latched = status_.fault_latched || inconsistent_;
  if (bus_off_) {
    why_ = "the CAN controller is bus-off (ip link set can0 type can restart-ms 100)";
    return ReadStatus::disconnected;
  }
  if (!seen_hb_) {
    if (now - opened_ns_ > t_.first_heartbeat_ns) why_ = "no heartbeat from the safety node within 1 s of opening the bus";
    return now - opened_ns_ > t_.first_heartbeat_ns ? ReadStatus::disconnected : ReadStatus::no_new_sample;
  }
  if (now - hb_ns_ > t_.heartbeat_ns) {
    why_ = "the safety node's heartbeat stopped";
    return ReadStatus::disconnected;
  }
  if (restarted_) {
    why_ = "the safety node restarted (boot-up frame while running)";
    return ReadStatus::error;
  }
  if (inconsistent_) {
    why_ = "the safety node's status bits are inconsistent";
    return ReadStatus::error;
  }
  const bool was_fresh = fresh_;
  fresh_ = false;
  return was_fresh ? ReadStatus::ok : ReadStatus::no_new_sample;
}

void CanSafetyNode::panic_stop() noexcept {
  if (panicked_.exchange(true)) return;
  if (!bus_up_) return;
  bus_->write(pcnl::can::encode_rpdo1(ids_, {false, false, rpdo_counter_}));
  bus_->write(pcnl::can::encode_heartbeat(ids_.host_heartbeat(), pcnl::can::kStopped));
}

WriteStatus CanSafetyNode::write(const SafetyNodeCommand& cmd) noexcept {
  if (!bus_up_) return WriteStatus::disconnected;
  if (panicked_.load(std::memory_order_relaxed)) return WriteStatus::dropped;  // the fatal path spoke last
  const std::int64_t now = clock_.now_ns();
  if (cmd.fault_ack && !last_ack_in_) ack_pending_ = true;  // a rising edge asks for one FAULT_ACK
  last_ack_in_ = cmd.fault_ack;
  WriteStatus st = WriteStatus::ok;
  auto send = [&](const Frame& f) {
    const int r = bus_->write(f);
    if (r < 0) st = WriteStatus::disconnected;
    else if (r == 0) ++counters_.tx_dropped, st = WriteStatus::dropped;
  };
  const bool active = lifecycle() == Lifecycle::active;
  if (now >= next_hb_) {
    send(pcnl::can::encode_heartbeat(ids_.host_heartbeat(), active ? pcnl::can::kOperational : pcnl::can::kPreOperational));
    next_hb_ = now + t_.host_heartbeat_period_ns;
  }
  if (active && now >= next_rpdo_) {
    send(pcnl::can::encode_rpdo1(ids_, {cmd.enable_request, ack_pending_, rpdo_counter_++}));
    ack_pending_ = false;
    next_rpdo_ = now + t_.rpdo_period_ns;
  }
  return st;
}

}  // namespace pcnl::hal::can
