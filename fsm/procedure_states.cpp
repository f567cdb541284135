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
    case kSetup: return m.refuse("setup: only from Standby");
    case kCalibrated:
    case kCalReopen:
    case kRegSolved:
    case kRegReopen:
    case kVerified: return m.refuse("setup: not in Setup (setup from Standby first)");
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
    case kEntrySignal: m.setup_interrupted_ = false; return m.handled();
    case kExitSignal: return m.handled();
    case kSetup: {
      if (!m.all_devices_up()) {
        char devices[64];
        return m.refuse_fmt("setup: devices not up: %s", m.missing_devices(devices, sizeof devices));
      }
      if (m.latch_.latched()) return m.refuse("setup: an interlock is latched: reset first");
      const State target = m.setup_entry();
      if (const char* why = m.blocker_for_motion(target)) return m.refuse_fmt("setup: %s", why);
      return m.tran(target);
    }
    case kCalReopen:  // calibrate invalidate: the tool was re-mounted
      m.calibrated_ = m.reg_solved_ = m.registered_ = false;
      return m.handled();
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
    case kRegistered:
      m.registered_ = true;
      m.registration_skipped_ = e.arg == 1;  // a base-frame scenario on a simulated box: nothing to verify
      if (e.arg == 0) m.suspect_ = false;
      return m.handled();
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
      const State target = m.setup_interrupted_ ? m.setup_resume_target() : m.resume_target();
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
    m.note_suspect(r, e.sig - kTripFirst);
    if (!safety::more_severe(r, m.fault_reaction_)) return m.handled();
    m.fault_reaction_ = r;
    m.fault_cause_ = FaultCause::interlock;
    return m.tran(m.fault_state(r));
  }
  switch (e.sig) {
    case kEntrySignal: m.pedal_needs_press_ = true; return m.handled();
    case kExitSignal: return m.handled();
    case kEstop:
      m.suspect_ = true;
      if (m.fault_reaction_ == Reaction::estop) return m.handled();
      m.fault_reaction_ = Reaction::estop;
      m.fault_cause_ = FaultCause::console_estop;
      return m.tran(&estop);
    case kHold: return m.handled();  // a safe state already holds
    case kAbort: return m.abort_from_fault();
    case kReset: {
      if (const InterlockMask still = m.latch_.try_reset(m.current_)) {
        // An anatomy trip within the margin: resume would go on inserting into it; the way out
        // is the withdrawal, whose own check (contact only) passes here.
        const bool way_out = m.tool_inside_ && (still & safety::bit(safety::Interlock::forbidden_region)) != 0 &&
                             (m.latch_.latched() & m.as_withdrawal().tripped) == 0;
        return m.refuse_persisting(still,
                                   way_out ? "reset refused, the cause persists: %s; abort withdraws the tool along its "
                                             "route (the withdrawal trips only on contact)"
                                           : "reset refused, the cause persists: %s",
                                   m.current_);
      }
      const bool aborted = m.aborted_;
      m.aborted_ = false;
      m.fault_cause_ = FaultCause::none;
      m.fault_reaction_ = Reaction::none;
      if (!aborted && (m.fault_interrupted_procedure_ || m.setup_interrupted_)) return m.tran(&paused);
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

// ======================================================================== Setup
// Each step advances only by an explicit command: the controller runs the solve or the check
// (its session holds the figures and says why not) and posts kCalibrated, kRegSolved or
// kVerified when it passed; `step` then moves on from a Solved or Verified leaf.

Ret ProcedureMachine::setup(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal: m.setup_interrupted_ = false; return m.handled();
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&cal_collecting);
    case kHold: m.setup_interrupted_ = true; return m.tran(&paused);
    case kAbort: return m.tran(&standby);  // leaves Setup; what was recorded stays for the next `setup`
    case kDeviceDown: return m.on_device_down(e);
    case kCalibrated:  // a new calibration anywhere in Setup: the registration made with the old tool is gone
      m.calibrated_ = true;
      m.reg_solved_ = m.registered_ = false;
      return m.tran(e.arg == 1 ? State(&reg_touching) : State(&cal_solved));
    case kCalReopen:
      m.calibrated_ = m.reg_solved_ = m.registered_ = false;
      return m.tran(&cal_collecting);
    case kRegSolved: return m.refuse("register solve: only in Registration");
    case kRegReopen:
      if (!m.calibrated_) return m.handled();
      m.reg_solved_ = m.registered_ = false;
      return m.tran(&reg_touching);
    case kVerified:
      if (e.arg != 1) return m.refuse("register verify: only in Verification");
      if (!m.calibrated_) return m.refuse("register use: no accepted tool calibration (calibrate solve or calibrate use FILE)");
      m.reg_solved_ = true;
      return m.tran(&verified);
  }
  return m.super(&root);
}

Ret ProcedureMachine::tool_calibration(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&cal_collecting);
  }
  return m.super(&setup);
}

Ret ProcedureMachine::cal_collecting(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kCalReopen: return m.handled();  // already collecting
  }
  return m.super(&tool_calibration);
}

Ret ProcedureMachine::cal_solved(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep: return m.tran(&reg_touching);
  }
  return m.super(&tool_calibration);
}

Ret ProcedureMachine::registration(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&reg_touching);
  }
  return m.super(&setup);
}

Ret ProcedureMachine::reg_touching(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kRegSolved:
      m.reg_solved_ = true;
      return m.tran(&reg_solved);
    case kRegReopen: return m.handled();  // already touching
  }
  return m.super(&registration);
}

Ret ProcedureMachine::reg_solved(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kStep: return m.tran(&ver_touching);
    case kRegSolved: return m.handled();  // solved again (a re-solve after the same touches)
  }
  return m.super(&registration);
}

Ret ProcedureMachine::verification(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kInitSignal: return m.tran(&ver_touching);
  }
  return m.super(&setup);
}

Ret ProcedureMachine::ver_touching(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kVerified: return m.tran(&verified);
  }
  return m.super(&verification);
}

Ret ProcedureMachine::verified(Hsm& h, const Event& e) {
  ProcedureMachine& m = me(h);
  switch (e.sig) {
    case kEntrySignal:
    case kExitSignal: return m.handled();
    case kVerified: return m.handled();  // verified again
    case kStep:  // posts registered: the verified registration is in force
      m.registered_ = true;
      m.registration_skipped_ = false;
      m.suspect_ = false;
      return m.tran(&standby);
  }
  return m.super(&verification);
}

}  // namespace pcnl::fsm
