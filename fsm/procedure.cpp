// The procedure machine's inputs (trips, commands, device events), what the tick reads from it
// (motion mode, armed interlocks) and its fault bookkeeping. The state handlers are in
// procedure_states.cpp, the console's queries (why not yet, path text) in procedure_console.cpp;
// the states themselves are listed once, in states.hpp.
#include "fsm/procedure.hpp"

#include <cstdio>
#include <cstring>

#include "fsm/states.hpp"

namespace pcnl::fsm {

namespace {

using safety::bit;
using safety::Interlock;
using safety::InterlockMask;
using safety::Reaction;

constexpr InterlockMask kGeneral = bit(Interlock::estop_chain) | bit(Interlock::safety_node_fault) |
                                   bit(Interlock::heartbeat_haptic) | bit(Interlock::heartbeat_arm) |
                                   bit(Interlock::heartbeat_can_node) | bit(Interlock::joint_divergence) |
                                   bit(Interlock::joint_speed) | bit(Interlock::non_finite) | bit(Interlock::tick_overrun);
constexpr InterlockMask kMotion = kGeneral | bit(Interlock::enable_pedal) | bit(Interlock::joint_limit_margin) |
                                  bit(Interlock::workspace_box) | bit(Interlock::forbidden_region) | bit(Interlock::ik_failure);

}  // namespace

ProcedureMachine::ProcedureMachine(const std::array<Reaction, safety::kInterlockCount>& reactions)
    : Hsm(&initial), reactions_(reactions) {}

// ======================================================================== inputs

InterlockMask ProcedureMachine::observe(const safety::Evaluation& e, bool pedal_enabled, std::int64_t now_ns) noexcept {
  current_ = e;
  withdrawal_ = e;  // until the runner judges this tick as the withdrawal would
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

MotionMode ProcedureMachine::motion_mode() const noexcept { return mode_in(state(), puncture_mode_); }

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

// ======================================================================== faults

State ProcedureMachine::fault_state(Reaction r) const {
  switch (r) {
    case Reaction::estop: return &estop;
    case Reaction::controlled_stop: return &controlled_stop;
    default: return &safe_hold;
  }
}

void ProcedureMachine::note_suspect(Reaction r, int interlock) {
  // An e-stop or a collision (the arm did not follow its command) may have moved the base or
  // the patient: the registration must be verified again before a procedure.
  if (r == Reaction::estop || interlock == static_cast<int>(Interlock::joint_divergence)) suspect_ = true;
}

Ret ProcedureMachine::to_fault(FaultCause cause, Reaction r) {
  // Action before the exit chain: state() is still the leaf we are leaving.
  if (is_in(&setup)) setup_interrupted_ = true;
  fault_interrupted_procedure_ = is_in(&procedure) || (is_in(&paused) && !setup_interrupted_);
  if (cause == FaultCause::console_estop) suspect_ = true;
  fault_cause_ = cause;
  fault_reaction_ = r;
  return tran(fault_state(r));
}

Ret ProcedureMachine::on_trip(const Event& e) {
  const Reaction r = reactions_[e.sig - kTripFirst];
  note_suspect(r, e.sig - kTripFirst);
  return to_fault(FaultCause::interlock, r);
}

const char* ProcedureMachine::blocker_for_retraction() const {
  if (!device_up(hal::DeviceId::arm) || !device_up(hal::DeviceId::safety_node)) {
    char devices[64];
    std::snprintf(why_.data(), why_.size(),
                  "abort: holding: the retraction needs the arm and the safety node, and %s is down (status says "
                  "what its recovery is doing)",
                  missing_devices(devices, sizeof devices));
    return why_.data();
  }
  if (const char* why = blocker_for_motion(&withdrawing)) {
    std::snprintf(why_.data(), why_.size(), "abort: holding: %s", why);
    return why_.data();
  }
  return nullptr;
}

// A reset of the latch was refused: name the first interlock that still trips, as `judged` saw it.
Ret ProcedureMachine::refuse_persisting(InterlockMask still, const char* fmt, const safety::Evaluation& judged) {
  for (int k = 0; k < safety::kInterlockCount; ++k) {
    if (!(still & (InterlockMask{1} << k))) continue;
    char what[160];
    safety::describe(static_cast<safety::Interlock>(k), judged.info[k], what, sizeof what);
    return refuse_fmt(fmt, what);
  }
  return refuse_fmt(fmt, "an interlock is still latched");
}

safety::Evaluation ProcedureMachine::as_withdrawal() const noexcept {
  constexpr InterlockMask kRegion = bit(Interlock::forbidden_region);
  safety::Evaluation e = current_;
  e.tripped = (current_.tripped & ~kRegion) | (withdrawal_.tripped & kRegion);
  e.info[static_cast<int>(Interlock::forbidden_region)] = withdrawal_.info[static_cast<int>(Interlock::forbidden_region)];
  return e;
}

// In Fault: with the tool outside, abandon; inside, clear the fault and retract if nothing
// stands in the way, else hold and say why. The latch is reset against this tick judged as the
// withdrawal judges it: the anatomy trips only on contact, so a trip within the margin does not
// keep the tool in the patient (the withdrawal retraces the insertion's track, which was clear
// up to the trip), while a tool in contact stays held: the withdrawal would trip at once, and
// the controller moves no tool that touches a structure.
Ret ProcedureMachine::abort_from_fault() {
  if (!tool_inside_) {
    aborted_ = true;
    return handled();  // reset returns to Standby
  }
  if (const char* why = blocker_for_retraction()) return refuse(why);  // before the latch: no side effect
  const safety::Evaluation judged = as_withdrawal();
  if (const InterlockMask still = latch_.try_reset(judged)) {
    const safety::TripInfo& t = judged.info[static_cast<int>(Interlock::forbidden_region)];
    if ((still & bit(Interlock::forbidden_region)) != 0 && t.index >= safety::kAnatomyIndexBase) {
      return refuse_persisting(bit(Interlock::forbidden_region),
                               "abort: holding in Fault, the cause persists even as the withdrawal judges it (only "
                               "contact trips): %s. The controller moves no tool in contact with the anatomy (or not "
                               "judged clear of it) and has no other way out (reset is refused too): the arm holds the "
                               "tool where it is",
                               judged);
    }
    return refuse_persisting(still, "abort: holding in Fault, the cause persists: %s", judged);
  }
  aborted_ = false;
  fault_cause_ = FaultCause::none;
  fault_reaction_ = Reaction::none;
  return tran(&withdrawing);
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

State ProcedureMachine::setup_resume_target() const {
  const State step = history(&setup, &tool_calibration);
  State leaf = nullptr;
  if (step == &tool_calibration) leaf = history(&tool_calibration, &cal_collecting);
  else if (step == &registration) leaf = history(&registration, &reg_touching);
  else leaf = history(&verification, &ver_touching);
  // A step solved before may no longer hold (an e-stop made the registration suspect).
  if (leaf == &cal_solved && !calibrated_) return &cal_collecting;
  if (leaf == &reg_solved && !reg_solved_) return &reg_touching;
  if (leaf == &verified && suspect_) return &ver_touching;
  return leaf;
}

State ProcedureMachine::setup_entry() const {
  if (!calibrated_) return &cal_collecting;
  if (!reg_solved_) return &reg_touching;
  return &ver_touching;
}

}  // namespace pcnl::fsm
