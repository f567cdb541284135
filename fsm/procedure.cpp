#include "fsm/procedure.hpp"

#include <cstdio>
#include <cstring>

namespace pcnl::fsm {

namespace {

using safety::bit;
using safety::Interlock;
using safety::InterlockMask;
using safety::Reaction;

constexpr InterlockMask kGeneral =
    bit(Interlock::estop_chain) | bit(Interlock::safety_node_fault) |
    bit(Interlock::heartbeat_haptic) | bit(Interlock::heartbeat_arm) |
    bit(Interlock::heartbeat_can_node) | bit(Interlock::joint_divergence) |
    bit(Interlock::joint_speed) | bit(Interlock::non_finite) | bit(Interlock::tick_overrun);
constexpr InterlockMask kMotion = kGeneral | bit(Interlock::enable_pedal) |
                                  bit(Interlock::joint_limit_margin) |
                                  bit(Interlock::workspace_box) |
                                  bit(Interlock::forbidden_region) | bit(Interlock::ik_failure);

const char* device_list(const std::array<bool, hal::kDeviceCount>& up, char* buf, std::size_t n) {
  buf[0] = 0;
  for (int d = 0; d < hal::kDeviceCount; ++d) {
    if (up[d]) continue;
    const std::size_t len = std::strlen(buf);
    std::snprintf(buf + len, n - len, "%s%s", len ? ", " : "", hal::to_string(static_cast<hal::DeviceId>(d)));
  }
  return buf;
}

}  // namespace

const char* to_string(MotionMode m) noexcept {
  switch (m) {
    case MotionMode::none: return "none";
    case MotionMode::hold: return "hold";
    case MotionMode::approach: return "approach";
    case MotionMode::align: return "align";
    case MotionMode::insert_auto: return "insert_auto";
    case MotionMode::insert_teleop: return "insert_teleop";
    case MotionMode::teleop: return "teleop";
    case MotionMode::retract: return "retract";
    case MotionMode::stop: return "stop";
  }
  return "?";
}

ProcedureMachine::ProcedureMachine(const std::array<Reaction, safety::kInterlockCount>& reactions)
    : Hsm(&initial), reactions_(reactions) {}

// ======================================================================== inputs

InterlockMask ProcedureMachine::observe(const safety::Evaluation& e, bool pedal_enabled,
                                        std::int64_t now_ns) noexcept {
  current_ = e;
  if (pedal_enabled && !pedal_) pedal_needs_press_ = false;  // a fresh press
  pedal_ = pedal_enabled;
  const InterlockMask fresh = latch_.update(e, now_ns);
  // Most severe first, so that the first transition already lands in the final safe state.
  for (int r = static_cast<int>(Reaction::estop); r > static_cast<int>(Reaction::none); --r) {
    for (int k = 0; k < safety::kInterlockCount; ++k) {
      if ((fresh & (InterlockMask{1} << k)) && static_cast<int>(reactions_[k]) == r) {
        dispatch(Event{trip_signal(static_cast<Interlock>(k)), 0});
      }
    }
  }
  return fresh;
}

bool ProcedureMachine::command(Signal sig, std::int32_t arg) noexcept {
  refused_ = false;
  refusal_[0] = 0;
  dispatch(Event{sig, arg});
  return !refused_;
}

Ret ProcedureMachine::refuse(const char* why) {
  refused_ = true;
  std::snprintf(refusal_.data(), refusal_.size(), "%s", why);
  return handled();
}

Ret ProcedureMachine::refuse_fmt(const char* fmt, const char* arg) {
  refused_ = true;
  std::snprintf(refusal_.data(), refusal_.size(), fmt, arg);
  return handled();
}

void ProcedureMachine::note_device(const Event& e) {
  if (e.arg >= 0 && e.arg < hal::kDeviceCount) up_[e.arg] = e.sig == kDeviceUp;
}

Reaction ProcedureMachine::device_reaction(std::int32_t device) const {
  switch (static_cast<hal::DeviceId>(device)) {
    case hal::DeviceId::haptic: return reactions_[static_cast<int>(Interlock::heartbeat_haptic)];
    case hal::DeviceId::arm: return reactions_[static_cast<int>(Interlock::heartbeat_arm)];
    case hal::DeviceId::safety_node: return reactions_[static_cast<int>(Interlock::heartbeat_can_node)];
  }
  return Reaction::controlled_stop;
}

/// A device lost during a procedure (or while paused) trips its heartbeat's reaction.
Ret ProcedureMachine::on_device_down(const Event& e) {
  note_device(e);
  return to_fault(FaultCause::device_down, device_reaction(e.arg));
}

bool ProcedureMachine::set_puncture_mode(PunctureMode m) noexcept {
  refused_ = false;
  refusal_[0] = 0;
  if (state() != &Hsm::top && !is_in(&boot) && !is_in(&standby)) {
    refuse("puncture mode: changes only in Boot or Standby");
    return false;
  }
  puncture_mode_ = m;
  return true;
}

// ======================================================================== what the tick reads

MotionMode ProcedureMachine::mode_of(State s, PunctureMode pm) noexcept {
  if (s == &approach) return MotionMode::approach;
  if (s == &puncture_aligning || s == &navigation_aligning) return MotionMode::align;
  if (s == &inserting) return pm == PunctureMode::autonomous ? MotionMode::insert_auto : MotionMode::insert_teleop;
  if (s == &teleop) return MotionMode::teleop;
  if (s == &withdrawing) return MotionMode::retract;
  if (s == &controlled_stop || s == &estop) return MotionMode::stop;
  if (s == &connecting || s == &Hsm::top) return MotionMode::none;
  return MotionMode::hold;
}

MotionMode ProcedureMachine::motion_mode() const noexcept { return mode_of(state(), puncture_mode_); }

InterlockMask ProcedureMachine::armed() const noexcept {
  const MotionMode m = motion_mode();
  if (m == MotionMode::none) {  // Boot: only the chain, once the node reports it
    return device_up(hal::DeviceId::safety_node) ? bit(Interlock::estop_chain) : 0;
  }
  InterlockMask a = moves(m) ? kMotion : kGeneral;
  if (renders_force(m)) a |= bit(Interlock::force_clamp);
  if (tool_inside_) a |= bit(Interlock::rcm_deviation);  // also in Fault: the needle is in
  return a & ~silent_heartbeats();
}

InterlockMask ProcedureMachine::silent_heartbeats() const noexcept {
  // A device that is down has no heartbeat to watch; going down tripped its reaction already,
  // and resume and step wait for it to come back.
  InterlockMask m = 0;
  if (!device_up(hal::DeviceId::haptic)) m |= bit(Interlock::heartbeat_haptic);
  if (!device_up(hal::DeviceId::arm)) m |= bit(Interlock::heartbeat_arm);
  if (!device_up(hal::DeviceId::safety_node)) m |= bit(Interlock::heartbeat_can_node);
  return m;
}

const char* ProcedureMachine::blocker_for_motion(State target) const {
  if (!moves(mode_of(target, puncture_mode_))) return nullptr;
  if (!pedal_) return "press the enable pedal: the next step moves the robot";
  if (pedal_needs_press_) {
    return "release and press the enable pedal again: after a fault, motion re-engages only on a "
           "fresh press";
  }
  return nullptr;
}

const char* ProcedureMachine::why_not_step() const noexcept {
  const State s = state();
  char devices[64];
  auto say = [this](const char* text) {
    std::snprintf(why_.data(), why_.size(), "%s", text);
    return why_.data();
  };
  if (s == &connecting) {
    std::snprintf(why_.data(), why_.size(), "waiting for devices to come up: %s",
                  device_list(up_, devices, sizeof devices));
    return why_.data();
  }
  if (s == &standby) {
    if (!all_devices_up()) {
      std::snprintf(why_.data(), why_.size(), "devices not up: %s", device_list(up_, devices, sizeof devices));
      return why_.data();
    }
    if (plan_candidates_ == 0) return say("no plan loaded: load the planner's candidate paths");
    if (selected_ < 0) {
      std::snprintf(why_.data(), why_.size(), "no path selected: pick one of the %d candidates",
                    plan_candidates_);
      return why_.data();
    }
    if (!registered_) return say("entry point not registered to the robot base frame");
    if (latch_.latched()) return say("an interlock is latched: reset first");
    return blocker_for_motion(&approach);
  }
  if (s == &approach) return say("the robot is still moving to the stand-off pose");
  if (s == &await_incision) {
    return blocker_for_motion(puncture_mode_ == PunctureMode::autonomous ? State(&inserting)
                                                                         : State(&puncture_aligning));
  }
  if (s == &puncture_aligning || s == &navigation_aligning) {
    if (const char* b = blocker_for_motion(s == &puncture_aligning ? State(&inserting) : State(&teleop))) {
      std::snprintf(why_.data(), why_.size(), "aligning: %s", b);
      return why_.data();
    }
    return say("aligning: bring the handle to the tool tip");
  }
  if (s == &inserting) return say("the tool has not reached the calyx yet");
  if (s == &at_calyx || s == &complete) return nullptr;
  if (s == &teleop) return blocker_for_motion(&withdrawing);
  if (s == &withdrawing) return say("the tool is still being withdrawn");
  if (s == &paused) return say("paused: resume (or abort) first");
  if (is_in(&fault)) {
    std::snprintf(why_.data(), why_.size(), "in Fault (%.*s): reset first",
                  static_cast<int>(safety::name(fault_reaction_).size()), safety::name(fault_reaction_).data());
    return why_.data();
  }
  return say("no step from here");
}

const char* ProcedureMachine::state_name(State s) noexcept {
  struct Named {
    State s;
    const char* name;
  };
  static const Named kNames[] = {
      {&root, "Root"},           {&boot, "Boot"},
      {&connecting, "Connecting"}, {&standby, "Standby"},
      {&procedure, "Procedure"}, {&incision, "Incision"},
      {&approach, "Approach"},   {&await_incision, "AwaitIncision"},
      {&puncture, "Puncture"},   {&puncture_aligning, "Aligning"},
      {&inserting, "Inserting"}, {&at_calyx, "AtCalyx"},
      {&navigation, "Navigation"}, {&navigation_aligning, "Aligning"},
      {&teleop, "Teleop"},       {&retraction, "Retraction"},
      {&withdrawing, "Withdrawing"}, {&complete, "Complete"},
      {&paused, "Paused"},       {&fault, "Fault"},
      {&safe_hold, "SafeHold"},  {&controlled_stop, "ControlledStop"},
      {&estop, "EStop"},
  };
  for (const Named& n : kNames) {
    if (n.s == s) return n.name;
  }
  return "?";
}

std::size_t ProcedureMachine::path_text(char* out, std::size_t size) const noexcept {
  if (size == 0) return 0;
  std::array<State, kMaxDepth> path{};
  const int n = active_path(path);
  std::size_t len = 0;
  out[0] = 0;
  for (int i = 0; i < n; ++i) {
    if (path[i] == &root) continue;
    const int w = std::snprintf(out + len, size - len, "%s%s", len ? "/" : "", state_name(path[i]));
    if (w < 0 || len + static_cast<std::size_t>(w) >= size) return std::strlen(out);
    len += static_cast<std::size_t>(w);
  }
  return len;
}

// ======================================================================== faults

State ProcedureMachine::fault_state(Reaction r) const {
  switch (r) {
    case Reaction::estop: return &estop;
    case Reaction::controlled_stop: return &controlled_stop;
    default: return &safe_hold;
  }
}

Ret ProcedureMachine::to_fault(FaultCause cause, Reaction r) {
  // Action before the exit chain: state() is still the leaf we are leaving.
  fault_interrupted_procedure_ = is_in(&procedure) || is_in(&paused);
  fault_cause_ = cause;
  fault_reaction_ = r;
  return tran(fault_state(r));
}

Ret ProcedureMachine::on_trip(const Event& e) {
  const Reaction r = reactions_[e.sig - kTripFirst];
  return to_fault(FaultCause::interlock, r);
}

State ProcedureMachine::resume_target() const {
  const State phase = history(&procedure, &incision);
  State leaf = nullptr;
  if (phase == &incision) leaf = history(&incision, &approach);
  else if (phase == &puncture) leaf = history(&puncture, &inserting);
  else if (phase == &navigation) leaf = history(&navigation, &navigation_aligning);
  else leaf = history(&retraction, &withdrawing);
  // Teleoperation re-engages through its clutch, never with a jump.
  if (leaf == &teleop) return &navigation_aligning;
  if (leaf == &inserting && puncture_mode_ == PunctureMode::teleop) return &puncture_aligning;
  return leaf;
}

// ======================================================================== states

Ret ProcedureMachine::initial(Hsm& h, const Event&) { return me(h).tran(&boot); }

Ret ProcedureMachine::root(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  if (is_trip(e.sig)) return m.on_trip(e);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kEstop: return m.to_fault(FaultCause::console_estop, Reaction::estop);
    case kDeviceUp: case kDeviceDown: m.note_device(e); return m.handled();
    case kGoalReached: case kAligned: return m.handled();  // stale: the phase has moved on
    case kStep: return m.refuse(m.why_not_step());
    case kHold: return m.refuse("hold: only during a procedure");
    case kResume: return m.refuse("resume: nothing is paused");
    case kAbort: return m.refuse("abort: no procedure is running");
    case kReset: return m.refuse("reset: not in Fault");
    case kPlanLoaded: case kPlanSelected: case kRegistered:
      return m.refuse("plans and registration change only in Boot or Standby");
  }
  return m.super(&Hsm::top);
}

Ret ProcedureMachine::boot(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&connecting);
    case kPlanLoaded: case kPlanSelected: case kRegistered:
      return standby(h, e);  // the same rules as in Standby (no transition involved)
  }
  return m.super(&root);
}

Ret ProcedureMachine::connecting(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kDeviceUp:
      m.note_device(e);
      return m.all_devices_up() ? m.tran(&standby) : m.handled();
  }
  return m.super(&boot);
}

Ret ProcedureMachine::standby(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kStep: {
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&procedure);
    }
    case kDeviceDown:
      m.note_device(e);
      return m.tran(&connecting);
    case kPlanLoaded:
      if (e.arg < 1) return m.refuse("plan: expected at least one candidate path");
      m.plan_candidates_ = e.arg;
      m.selected_ = -1;
      return m.handled();
    case kPlanSelected:
      if (m.plan_candidates_ == 0) return m.refuse("select: no plan loaded");
      if (e.arg < 0 || e.arg >= m.plan_candidates_) {
        std::snprintf(m.refusal_.data(), m.refusal_.size(),
                      "select: expected a candidate from 0 to %d, found %d", m.plan_candidates_ - 1, e.arg);
        m.refused_ = true;
        return m.handled();
      }
      m.selected_ = e.arg;
      return m.handled();
    case kRegistered:
      m.registered_ = true;
      return m.handled();
  }
  return m.super(&root);
}

Ret ProcedureMachine::procedure(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&incision);
    case kHold: return m.tran(&paused);
    case kAbort:
      if (m.is_in(&retraction)) return m.refuse("abort: already retracting");
      if (!m.tool_inside_) {
        m.aborted_ = true;
        return m.to_fault(FaultCause::abort, Reaction::safe_hold);
      }
      if (const char* why = m.blocker_for_motion(&withdrawing)) return m.refuse(why);
      return m.tran(&withdrawing);
    case kDeviceDown: return m.on_device_down(e);
  }
  return m.super(&root);
}

Ret ProcedureMachine::incision(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&approach);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::approach(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kGoalReached: return m.tran(&await_incision);
  }
  return m.super(&incision);
}

Ret ProcedureMachine::await_incision(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kStep:  // the surgeon confirms the incision
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&puncture);
  }
  return m.super(&incision);
}

Ret ProcedureMachine::puncture(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal:
      return m.tran(m.puncture_mode_ == PunctureMode::autonomous ? State(&inserting)
                                                                 : State(&puncture_aligning));
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::puncture_aligning(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kAligned:
      if (const char* why = m.blocker_for_motion(&inserting)) return m.refuse(why);
      return m.tran(&inserting);
  }
  return m.super(&puncture);
}

Ret ProcedureMachine::inserting(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: m.tool_inside_ = true; return m.handled();
    case kExitSignal: return m.handled();
    case kGoalReached: return m.tran(&at_calyx);
  }
  return m.super(&puncture);
}

Ret ProcedureMachine::at_calyx(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kStep:
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&navigation);
  }
  return m.super(&puncture);
}

Ret ProcedureMachine::navigation(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&navigation_aligning);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::navigation_aligning(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kAligned:
      if (const char* why = m.blocker_for_motion(&teleop)) return m.refuse(why);
      return m.tran(&teleop);
  }
  return m.super(&navigation);
}

Ret ProcedureMachine::teleop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kStep:
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&retraction);
  }
  return m.super(&navigation);
}

Ret ProcedureMachine::retraction(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&withdrawing);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::withdrawing(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kGoalReached: return m.tran(&complete);
  }
  return m.super(&retraction);
}

Ret ProcedureMachine::complete(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: m.tool_inside_ = false; return m.handled();  // back at the stand-off pose
    case kExitSignal: return m.handled();
    case kStep:
      ++m.completed_;
      m.selected_ = -1;  // the next procedure starts from a fresh selection
      return m.tran(&standby);
  }
  return m.super(&retraction);
}

Ret ProcedureMachine::paused(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
    case kResume: {
      if (!m.all_devices_up()) {
        char devices[64];
        return m.refuse_fmt("resume: devices not up: %s", device_list(m.up_, devices, sizeof devices));
      }
      if (m.latch_.latched()) return m.refuse("resume: an interlock is latched");
      const State target = m.resume_target();
      if (const char* why = m.blocker_for_motion(target)) return m.refuse(why);
      return m.tran(target);
    }
    case kAbort:
      if (!m.tool_inside_) {
        m.aborted_ = true;
        return m.to_fault(FaultCause::abort, Reaction::safe_hold);
      }
      if (const char* why = m.blocker_for_motion(&withdrawing)) return m.refuse(why);
      return m.tran(&withdrawing);
    case kHold: return m.handled();  // already holding
    case kDeviceDown: return m.on_device_down(e);
  }
  return m.super(&root);
}

Ret ProcedureMachine::fault(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  if (is_trip(e.sig)) {  // only a more severe reaction moves the machine
    const Reaction r = m.reactions_[e.sig - kTripFirst];
    if (!safety::more_severe(r, m.fault_reaction_)) return m.handled();
    m.fault_reaction_ = r;
    m.fault_cause_ = FaultCause::interlock;
    return m.tran(m.fault_state(r));
  }
  switch (e.sig) {
    case kEntrySignal: m.pedal_needs_press_ = true; return m.handled();
    case kExitSignal: return m.handled();
    case kEstop:
      if (m.fault_reaction_ == Reaction::estop) return m.handled();
      m.fault_reaction_ = Reaction::estop;
      m.fault_cause_ = FaultCause::console_estop;
      return m.tran(&estop);
    case kHold: return m.handled();  // a safe state already holds
    case kReset: {
      const InterlockMask still = m.latch_.try_reset(m.current_);
      if (still) {
        for (int k = 0; k < safety::kInterlockCount; ++k) {
          if (!(still & (InterlockMask{1} << k))) continue;
          char what[160];
          safety::describe(static_cast<Interlock>(k), m.current_.info[k], what, sizeof what);
          return m.refuse_fmt("reset refused, the cause persists: %s", what);
        }
      }
      const bool aborted = m.aborted_;
      m.aborted_ = false;
      m.fault_cause_ = FaultCause::none;
      m.fault_reaction_ = Reaction::none;
      if (!aborted && m.fault_interrupted_procedure_) return m.tran(&paused);
      return m.tran(m.all_devices_up() ? State(&standby) : State(&connecting));
    }
    case kDeviceUp: m.note_device(e); return m.handled();
    case kDeviceDown: {  // escalate when the device's reaction is more severe
      m.note_device(e);
      const Reaction r = m.device_reaction(e.arg);
      if (!safety::more_severe(r, m.fault_reaction_)) return m.handled();
      m.fault_reaction_ = r;
      m.fault_cause_ = FaultCause::device_down;
      return m.tran(m.fault_state(r));
    }
  }
  return m.super(&root);
}

Ret ProcedureMachine::safe_hold(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

Ret ProcedureMachine::controlled_stop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

Ret ProcedureMachine::estop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

}  // namespace pcnl::fsm
