// The procedure machine as the console reads it: why `step` would be refused ("why not yet"),
// the active state's path text (from the table in states.hpp) and the motion modes' names.
#include <cstdio>
#include <cstring>

#include "fsm/procedure.hpp"
#include "fsm/states.hpp"

namespace pcnl::fsm {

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
    case MotionMode::setup: return "setup";
    case MotionMode::stop: return "stop";
  }
  return "?";
}

const char* ProcedureMachine::missing_devices(char* buf, std::size_t n) const {
  buf[0] = 0;
  for (int d = 0; d < hal::kDeviceCount; ++d) {
    if (up_[d]) continue;
    const std::size_t len = std::strlen(buf);
    std::snprintf(buf + len, n - len, "%s%s", len ? ", " : "", hal::to_string(static_cast<hal::DeviceId>(d)));
  }
  return buf;
}

const char* ProcedureMachine::blocker_for_motion(State target) const {
  if (!moves(mode_in(target, puncture_mode_))) return nullptr;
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
    std::snprintf(why_.data(), why_.size(), "waiting for devices to come up: %s", missing_devices(devices, sizeof devices));
    return why_.data();
  }
  if (s == &standby) {
    if (!all_devices_up()) {
      std::snprintf(why_.data(), why_.size(), "devices not up: %s", missing_devices(devices, sizeof devices));
      return why_.data();
    }
    if (plan_candidates_ == 0) return say("no plan loaded: load-plan FILE (a pcnl-plan path file)");
    if (selected_ < 0) {
      if (offered_ >= 0)
        std::snprintf(why_.data(), why_.size(), "no path selected: select-path %d (the loaded path file's candidate)", offered_);
      else std::snprintf(why_.data(), why_.size(), "no path selected: select-path 0 to %d", plan_candidates_ - 1);
      return why_.data();
    }
    if (!registered_)
      return say(
          "no verified registration: setup (tool calibration, registration, verification), or register use FILE in "
          "Setup");
    if (suspect_ && !registration_skipped_)
      return say("the registration is suspect after an e-stop or collision: setup, then register verify (one check touch)");
    if (registered_ && !registration_skipped_) {
      if (!path_tre_.evaluated)
        return say("the predicted TRE along the selected path is not known: load-plan FILE again, or register use FILE");
      if (path_tre_.exceeds()) {
        reg::path_tre_refusal(path_tre_, why_.data(), why_.size());
        return why_.data();
      }
    }
    if (latch_.latched()) return say("an interlock is latched: reset first");
    return blocker_for_motion(&approach);
  }
  if (s == &approach) return say("the robot is still moving to the stand-off pose");
  if (s == &await_incision) {
    return blocker_for_motion(puncture_mode_ == PunctureMode::autonomous ? State(&inserting) : State(&puncture_aligning));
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
  if (s == &cal_collecting)
    return say("tool calibration: seat the tip in the divot, calibrate add per pose (≥ 4, tilted two ways), then calibrate solve");
  if (s == &reg_touching) return say("registration: register touch NAME for each fit fiducial (≥ 4), then register solve");
  if (s == &ver_touching) return say("verification: touch a check fiducial, then register verify NAME");
  if (s == &cal_solved || s == &reg_solved || s == &verified) return nullptr;
  if (is_in(&fault)) {
    std::snprintf(why_.data(), why_.size(), "in Fault (%.*s): reset first",
                  static_cast<int>(safety::name(fault_reaction_).size()), safety::name(fault_reaction_).data());
    return why_.data();
  }
  return say("no step from here");
}

const char* ProcedureMachine::next_step_text() const noexcept {
  const State s = state();
  if (s == &standby) return "approach: the arm moves to the stand-off pose above the entry point";
  if (s == &await_incision)
    return puncture_mode_ == PunctureMode::autonomous ? "puncture: the robot inserts the tool along the route to the calyx"
                                                      : "puncture: align the handle, then insert along the route by hand";
  if (s == &at_calyx) return "navigation: align the handle, then steer the tip to the stone with guidance";
  if (s == &teleop) return "retraction: the robot withdraws the tool along the route";
  if (s == &complete) return "a new procedure: back to Standby";
  if (s == &cal_solved) return "registration: touch the fiducials with the calibrated tool";
  if (s == &reg_solved) return "verification: touch a check fiducial left out of the fit";
  if (s == &verified) return "back to Standby with the verified registration in force";
  return "";
}

bool ProcedureMachine::on_route() const noexcept {
  const State s = state();
  return s == &await_incision || is_in(&puncture) || is_in(&navigation) || s == &withdrawing || (is_in(&fault) && tool_inside_) ||
         (s == &paused && tool_inside_);
}

std::size_t ProcedureMachine::path_text(char* out, std::size_t size) const noexcept {
  if (size == 0) return 0;
  const StateInfo* s = state_info(state());
  std::snprintf(out, size, "%s", s ? s->path : "");
  return std::strlen(out);
}

}  // namespace pcnl::fsm
