// The controller's events (src/telemetry/event.hpp), found by comparing each tick with the one
// before: new trips with what they measured, devices up and down, the latch cleared, state
// changes and the entry into Fault; and the console's commands with who sent them. Everything
// here runs on the loop thread, formats into the event's fixed text and never allocates.
#include <cstdio>

#include "fsm/controller.hpp"
#include "fsm/states.hpp"

namespace pcnl::fsm {

namespace {

// "estop_chain|safety_node_fault" into `out` (truncated, terminated); no allocation.
void names_into(safety::InterlockMask m, char* out, std::size_t size) noexcept {
  std::size_t len = 0;
  out[0] = '\0';
  for (int k = 0; k < safety::kInterlockCount; ++k) {
    if (!(m & (safety::InterlockMask{1} << k))) continue;
    const std::string_view n = safety::name(static_cast<safety::Interlock>(k));
    const int w = std::snprintf(out + len, size - len, "%s%.*s", len ? "|" : "", static_cast<int>(n.size()), n.data());
    if (w < 0 || len + static_cast<std::size_t>(w) >= size) return;
    len += static_cast<std::size_t>(w);
  }
}

}  // namespace

void Controller::emit(telemetry::EventRecord& e) noexcept {
  e.t_ns = now_ns_;
  e.tick = ticks_;
  if (sink_ && !sink_->event(e)) ++events_dropped_;
}

void Controller::emit_trips(safety::InterlockMask fresh) noexcept {
  const safety::InterlockLatch& latch = runner_.machine().latch();
  for (int k = 0; k < safety::kInterlockCount; ++k) {
    if (!(fresh & (safety::InterlockMask{1} << k))) continue;
    const auto i = static_cast<safety::Interlock>(k);
    const safety::TripInfo& t = latch.info(i);
    telemetry::EventRecord e;
    e.kind = telemetry::EventKind::trip;
    e.subject = static_cast<std::uint8_t>(k);
    e.value = t.value, e.limit = t.limit, e.index = t.index;
    safety::describe(i, t, e.text.data(), e.text.size());
    emit(e);
  }
}

void Controller::emit_devices() noexcept {
  const hal::Device* devs[] = {&devices_.haptic, &devices_.arm, &devices_.node};
  for (int d = 0; d < hal::kDeviceCount; ++d) {
    const bool up = runner_.machine().device_up(static_cast<hal::DeviceId>(d));
    if (up == last_up_[static_cast<std::size_t>(d)]) continue;
    last_up_[static_cast<std::size_t>(d)] = up;
    telemetry::EventRecord e;
    e.kind = up ? telemetry::EventKind::device_up : telemetry::EventKind::device_down;
    e.subject = static_cast<std::uint8_t>(d);
    e.say("%s", up ? "" : devs[d]->last_error());
    emit(e);
  }
}

void Controller::emit_events(safety::InterlockMask latched) noexcept {
  emit_trips(latched & ~last_latched_);
  emit_devices();
  if (last_latched_ != 0 && latched == 0) {
    telemetry::EventRecord e;
    e.kind = telemetry::EventKind::latch_cleared;
    e.from = last_latched_;
    char n[160];
    names_into(last_latched_, n, sizeof n);
    e.say("latch cleared (was %s)", n);
    emit(e);
  }
  if (rec_.state == last_state_) return;
  telemetry::EventRecord e;
  e.kind = telemetry::EventKind::state;
  e.from = last_state_, e.to = rec_.state;
  e.say("%s -> %s", state_path_of_id(last_state_), state_path_of_id(rec_.state));
  emit(e);
  const bool fault = (rec_.flags & telemetry::kFault) != 0;
  if (fault && !last_fault_) {
    telemetry::EventRecord f;
    f.kind = telemetry::EventKind::fault;
    f.from = latched, f.to = rec_.state;
    char n[160];
    names_into(latched, n, sizeof n);
    f.say("entered %s: %s", state_path_of_id(rec_.state), latched ? n : "no interlock latched (a console estop or abort)");
    emit(f);
  }
  last_fault_ = fault;
}

void Controller::log_command(const char* who, const control::Command& c, const char* reply) noexcept {
  telemetry::EventRecord e;
  e.kind = telemetry::EventKind::command;
  if (c.kind == control::CommandKind::select_path) e.say("%s: %s %d -> %s", who, control::name(c.kind), c.arg, reply);
  else if (c.kind == control::CommandKind::sim || c.kind == control::CommandKind::load_plan ||
           c.kind == control::CommandKind::calibrate || c.kind == control::CommandKind::reg || c.kind == control::CommandKind::jog)
    e.say("%s: %s %s -> %s", who, control::name(c.kind), c.text.data(), reply);
  else e.say("%s: %s -> %s", who, control::name(c.kind), reply);
  emit(e);
}

}  // namespace pcnl::fsm
