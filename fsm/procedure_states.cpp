// The procedure machine's state handlers, one per state of the table in states.hpp, each of
// the shape `switch (signal) { entry; exit; init; events…; default: return super(parent); }`.
// test/fsm/test_states.cpp checks every super() against the table's parent.
#include <cstdio>

#include "fsm/procedure.hpp"

namespace pcnl::fsm {

namespace {
using safety::InterlockMask;
using safety::Reaction;
}  // namespace

// ======================================================================== states

Ret ProcedureMachine::initial(Hsm& h, const Event&) { return me(h).tran(&boot); }

Ret ProcedureMachine::root(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  if (is_trip(e.sig)) return m.on_trip(e);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kEstop: return m.to_fault(FaultCause::console_estop, Reaction::estop);
    case kDeviceUp:
    case kDeviceDown: m.note_device(e); return m.handled();
    case kGoalReached:
    case kAligned: return m.handled();  // stale: the phase has moved on
    case kStep: return m.refuse(m.why_not_step());
    case kHold: return m.refuse("hold: only during a procedure");
    case kResume: return m.refuse("resume: nothing is paused");
    case kAbort: return m.refuse("abort: no procedure is running");
    case kReset: return m.refuse("reset: not in Fault");
    case kPlanLoaded:
    case kPlanSelected:
    case kRegistered: return m.refuse("plans and registration change only in Boot or Standby");
  }
  return m.super(&Hsm::top);
}

Ret ProcedureMachine::boot(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&connecting);
    case kPlanLoaded:
    case kPlanSelected:
    case kRegistered: return standby(h, e);  // the same rules as in Standby (no transition involved)
  }
  return m.super(&root);
}

Ret ProcedureMachine::connecting(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kDeviceUp: m.note_device(e); return m.all_devices_up() ? m.tran(&standby) : m.handled();
  }
  return m.super(&boot);
}

Ret ProcedureMachine::standby(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep: {
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&procedure);
    }
    case kDeviceDown: m.note_device(e); return m.tran(&connecting);
    case kPlanLoaded:
      if (e.arg < 1) return m.refuse("plan: expected at least one candidate path");
      m.plan_candidates_ = e.arg;
      m.selected_ = -1;
      return m.handled();
    case kPlanSelected:
      if (m.plan_candidates_ == 0) return m.refuse("select: no plan loaded");
      if (e.arg < 0 || e.arg >= m.plan_candidates_) {
        std::snprintf(m.refusal_.data(), m.refusal_.size(), "select: expected a candidate from 0 to %d, found %d",
                      m.plan_candidates_ - 1, e.arg);
        m.refused_ = true;
        return m.handled();
      }
      m.selected_ = e.arg;
      return m.handled();
    case kRegistered: m.registered_ = true; return m.handled();
  }
  return m.super(&root);
}

Ret ProcedureMachine::procedure(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&incision);
    case kHold: return m.tran(&paused);
    case kAbort:
      if (m.is_in(&retraction)) return m.refuse("abort: already retracting");
      if (!m.tool_inside_) {
        m.aborted_ = true;
        return m.to_fault(FaultCause::abort, Reaction::safe_hold);
      }
      if (const char* why = m.blocker_for_retraction()) return m.refuse(why);
      return m.tran(&withdrawing);
    case kDeviceDown: return m.on_device_down(e);
  }
  return m.super(&root);
}

Ret ProcedureMachine::incision(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&approach);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::approach(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kGoalReached: return m.tran(&await_incision);
  }
  return m.super(&incision);
}

Ret ProcedureMachine::await_incision(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep:  // the surgeon confirms the incision
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&puncture);
  }
  return m.super(&incision);
}

Ret ProcedureMachine::puncture(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(m.puncture_mode_ == PunctureMode::autonomous ? State(&inserting) : State(&puncture_aligning));
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::puncture_aligning(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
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
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep:
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&navigation);
  }
  return m.super(&puncture);
}

Ret ProcedureMachine::navigation(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&navigation_aligning);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::navigation_aligning(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kAligned:
      if (const char* why = m.blocker_for_motion(&teleop)) return m.refuse(why);
      return m.tran(&teleop);
  }
  return m.super(&navigation);
}

Ret ProcedureMachine::teleop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep:
      if (const char* why = m.why_not_step()) return m.refuse(why);
      return m.tran(&retraction);
  }
  return m.super(&navigation);
}

Ret ProcedureMachine::retraction(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&withdrawing);
  }
  return m.super(&procedure);
}

Ret ProcedureMachine::withdrawing(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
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
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kResume: {
      if (!m.all_devices_up()) {
        char devices[64];
        return m.refuse_fmt(
            "resume: devices not up: %s (status shows what their recovery is doing; activate brings "
            "back a device that has reconnected)",
            m.missing_devices(devices, sizeof devices));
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
      if (const char* why = m.blocker_for_retraction()) return m.refuse(why);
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
    case kAbort: return m.abort_from_fault();
    case kReset: {
      if (const InterlockMask still = m.latch_.try_reset(m.current_))
        return m.refuse_persisting(still, "reset refused, the cause persists: %s");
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
    case kEntrySignal:
    case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

Ret ProcedureMachine::controlled_stop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

Ret ProcedureMachine::estop(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
  }
  return m.super(&fault);
}

}  // namespace pcnl::fsm
