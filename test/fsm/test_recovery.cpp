// Recovery from every fault, end to end on the simulated box (issue 16, point 4): one test per
// fault × phase. Each injects the fault while the phase moves the robot, checks that the
// machine lands in the documented safe state, then does what an operator does to get out —
// clear the cause, reset (refused while the cause persists), a fresh pedal press, resume — and
// the procedure runs on to its end; where the fault leaves no way to go on (the Falcon gone),
// abort retracts the tool along the route instead. Every case ends with the tool outside.
//
//   fault            safe state             way out
//   estop            Fault/EStop            release, reset, pedal, resume
//   pedal_release    Fault/SafeHold         press again, reset, resume
//   falcon_unplug    Fault/SafeHold         reset, pedal, abort (retract without the Falcon)
//   falcon_replug    Fault/SafeHold         replug (reconnects itself), activate (the hand homes the
//                                           grip), reset, pedal, resume
//   can_silence      Fault/ControlledStop   heartbeat back, reset, pedal, resume
//   arm_link_drop    Fault/ControlledStop   link back (reconnects itself), activate, reset, pedal, resume
//   arm_error        Fault/ControlledStop   reset (ResetError + ResumeMotion), pedal, resume
#include <gtest/gtest.h>

#include <ostream>
#include <string>

#include "test/support/sim_box.hpp"

namespace pcnl {
namespace {

using control::CommandKind;

bool starts(const std::string& s, const char* p) { return s.rfind(p, 0) == 0; }

struct Phase {
  const char* name;
  const char* leaf;  ///< where the fault is injected
};

enum class WayOut { resume, abort };
/// The device that reconnects by itself once the cause is cleared and then waits for the
/// operator's `activate` (none: nothing to activate).
enum class Reconnects { none, arm, haptic };

struct Fault {
  const char* name;
  const char* inject;   ///< the world's action (pcnld: `sim …`)
  const char* safe;     ///< the documented safe state
  const char* persist;  ///< a reset refused while the cause persists: "" when the cause clears itself
  const char* clear;    ///< the world's action that clears the cause ("" none)
  WayOut way;
  Reconnects reconnects = Reconnects::none;
};

struct Case {
  Fault fault;
  Phase phase;
};

// Standby → … → the phase's moving leaf, a little way in.
bool walk_to(testing::SimRig& rig, const Phase& p) {
  if (!rig.run_until("Standby", 3000)) return false;
  if (!starts(rig.command(CommandKind::select_path, testing::SimRig::kCandidate), "ok")) return false;
  const std::string ph = p.name;
  if (ph == "incision") {
    if (!starts(rig.command(CommandKind::step), "ok")) return false;
    for (int k = 0; k < 300; ++k) rig.tick();
    return rig.state().find(p.leaf) != std::string::npos;
  }
  if (ph == "puncture") {
    if (!starts(rig.command(CommandKind::step), "ok") || !rig.run_until("AwaitIncision", 30000)) return false;
    if (!starts(rig.command(CommandKind::step), "ok")) return false;
    for (int k = 0; k < 2500; ++k) rig.tick();
    return rig.state().find(p.leaf) != std::string::npos;
  }
  // Navigation and retraction: through to teleop first.
  const bool ok = starts(rig.command(CommandKind::step), "ok") && rig.run_until("AwaitIncision", 30000) &&
                  starts(rig.command(CommandKind::step), "ok") && rig.run_until("AtCalyx", 30000) &&
                  starts(rig.command(CommandKind::step), "ok") && rig.run_until("Navigation/Teleop", 20000);
  if (!ok) return false;
  for (int k = 0; k < 500; ++k) rig.tick();
  if (ph == "retraction") {
    if (!starts(rig.command(CommandKind::step), "ok")) return false;
    for (int k = 0; k < 300; ++k) rig.tick();
  }
  return rig.state().find(p.leaf) != std::string::npos;
}

// From wherever the procedure is, every step it asks for, until Complete.
bool finish(testing::SimRig& rig) {
  for (int k = 0; k < 120000; ++k) {
    const std::string s = rig.state();
    if (s.find("Complete") != std::string::npos) return true;
    if (s.find("AwaitIncision") != std::string::npos || s.find("AtCalyx") != std::string::npos ||
        (s.find("Teleop") != std::string::npos && k > 0 && k % 3000 == 0)) {
      if (!starts(rig.command(CommandKind::step), "ok")) return false;
    }
    if (s.find("Fault") != std::string::npos || s.find("Paused") != std::string::npos) return false;
    rig.tick();
  }
  return false;
}

void act(testing::SimRig& rig, const char* a) { ASSERT_EQ(rig.sys->world().act(a), hal::WorldStatus::ok) << a; }

// The operator's way out of Fault; returns the reply that settled it.
void recover(testing::SimRig& rig, const Fault& f) {
  if (*f.persist) {
    const std::string r = rig.command(CommandKind::reset);
    EXPECT_TRUE(starts(r, "refused: reset refused, the cause persists")) << r;
    EXPECT_NE(r.find(f.persist), std::string::npos) << r;
  }
  if (*f.clear) act(rig, f.clear);
  if (f.reconnects != Reconnects::none) {  // the backend reconnects by itself, then waits for the operator
    hal::Device& d = f.reconnects == Reconnects::arm ? static_cast<hal::Device&>(*rig.sys->box().arm)
                                                     : static_cast<hal::Device&>(*rig.sys->box().haptic);
    for (int k = 0; k < 20000 && d.lifecycle() != hal::Lifecycle::inactive; ++k) rig.tick();
    ASSERT_EQ(d.lifecycle(), hal::Lifecycle::inactive) << d.last_error() << " / " << d.recovery_text();
    const std::string a = rig.command(CommandKind::activate);
    ASSERT_TRUE(starts(a, "ok activate")) << a;
    for (int k = 0; k < 30000 && d.lifecycle() != hal::Lifecycle::active; ++k) rig.tick();
    ASSERT_EQ(d.lifecycle(), hal::Lifecycle::active) << d.last_error() << " / " << d.recovery_text();
  }
  for (int k = 0; k < 200; ++k) rig.tick();  // the cause has cleared
  const std::string r = rig.command(CommandKind::reset);
  ASSERT_TRUE(starts(r, "ok reset")) << r;
  act(rig, "pedal release");
  for (int k = 0; k < 50; ++k) rig.tick();
  act(rig, "pedal press");
  for (int k = 0; k < 2000 && !rig.ctrl->runner().machine().all_devices_up(); ++k) rig.tick();
  for (int k = 0; k < 50; ++k) rig.tick();
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.fault.name << " in " << c.phase.name; }

class Recovery : public ::testing::TestWithParam<Case> {};

TEST_P(Recovery, EndsInTheSafeStateThenRecoversOrAbortsWithTheToolOutside) {
  const Case& c = GetParam();
  testing::SimRig rig(std::string("recovery_") + c.fault.name + "_" + c.phase.name);
  ASSERT_TRUE(walk_to(rig, c.phase)) << c.phase.name << ": " << rig.state();
  act(rig, c.fault.inject);
  ASSERT_TRUE(rig.run_until(c.fault.safe, 500)) << c.fault.name << " in " << c.phase.name << ": " << rig.state();
  for (int k = 0; k < 300; ++k) rig.tick();
  ASSERT_NE(rig.state().find(c.fault.safe), std::string::npos) << "stays safe: " << rig.state();

  recover(rig, c.fault);
  if (HasFatalFailure()) return;
  const bool inside = rig.ctrl->runner().machine().tool_inside();
  if (c.fault.way == WayOut::resume) {
    const std::string r = rig.command(CommandKind::resume);
    ASSERT_TRUE(starts(r, "ok resume")) << r;
    ASSERT_TRUE(finish(rig)) << "after resume the procedure stopped in " << rig.state() << " ("
                             << rig.ctrl->runner().status().why_not.data() << ")";
    EXPECT_EQ(rig.ctrl->runner().machine().latch().latched(), 0u) << "no new trip after the recovery";
  } else {
    const std::string r = rig.command(CommandKind::abort);
    ASSERT_TRUE(starts(r, "ok abort")) << r;
    if (inside) {
      ASSERT_TRUE(rig.run_until("Complete", 120000)) << "the retraction stopped in " << rig.state();
    } else {  // nothing inside: abandoned, and reset returns to Standby
      for (int k = 0; k < 50; ++k) rig.tick();
      const std::string rs = rig.command(CommandKind::reset);
      ASSERT_TRUE(starts(rs, "ok reset")) << rs;
      // Standby, or Connecting while a device is still down (the unplugged Falcon).
      EXPECT_TRUE(rig.state() == "Standby" || rig.state() == "Boot/Connecting") << rig.state();
    }
  }
  EXPECT_FALSE(rig.ctrl->runner().machine().tool_inside()) << "the tool ends outside the body";
}

// Abort is never a dead end: with the tool inside and the way blocked it holds and says why;
// once the way is clear the same abort retracts.
TEST(RecoveryAbort, InsideWithTheArmDownItHoldsAndSaysWhyThenRetractsOnceTheArmIsBack) {
  testing::SimRig rig("abort_arm_down");
  ASSERT_TRUE(walk_to(rig, {"puncture", "Puncture/Inserting"})) << rig.state();
  act(rig, "drop-arm");
  ASSERT_TRUE(rig.run_until("Fault/ControlledStop", 500)) << rig.state();
  std::string r = rig.command(CommandKind::abort);
  EXPECT_EQ(r,
            "refused: abort: holding: the retraction needs the arm and the safety node, and arm is down (status says "
            "what its recovery is doing)");
  EXPECT_NE(rig.state().find("Fault/ControlledStop"), std::string::npos) << "holds: " << rig.state();
  act(rig, "restore-arm");
  for (int k = 0; k < 20000 && rig.sys->box().arm->lifecycle() != hal::Lifecycle::inactive; ++k) rig.tick();
  ASSERT_TRUE(starts(rig.command(CommandKind::activate), "ok activate"));
  for (int k = 0; k < 30000 && !rig.ctrl->runner().machine().device_up(hal::DeviceId::arm); ++k) rig.tick();
  r = rig.command(CommandKind::abort);
  EXPECT_EQ(r.rfind("refused: abort: holding: release and press the enable pedal again", 0), 0u) << r;
  act(rig, "pedal release");
  for (int k = 0; k < 50; ++k) rig.tick();
  act(rig, "pedal press");
  for (int k = 0; k < 50; ++k) rig.tick();
  r = rig.command(CommandKind::abort);
  ASSERT_EQ(r, "ok abort: Procedure/Retraction/Withdrawing");
  ASSERT_TRUE(rig.run_until("Complete", 120000)) << rig.state();
  EXPECT_FALSE(rig.ctrl->runner().machine().tool_inside());
}

TEST(RecoveryAbort, InsideWhileTheEstopIsStillPressedItHoldsAndNamesTheCause) {
  testing::SimRig rig("abort_estop");
  ASSERT_TRUE(walk_to(rig, {"navigation", "Navigation/Teleop"})) << rig.state();
  act(rig, "estop press");
  ASSERT_TRUE(rig.run_until("Fault/EStop", 500)) << rig.state();
  act(rig, "pedal release");
  for (int k = 0; k < 50; ++k) rig.tick();
  act(rig, "pedal press");
  for (int k = 0; k < 50; ++k) rig.tick();
  const std::string r = rig.command(CommandKind::abort);
  EXPECT_EQ(r.rfind("refused: abort: holding in Fault, the cause persists: ", 0), 0u) << r;
  EXPECT_NE(rig.state().find("Fault/EStop"), std::string::npos) << rig.state();
  EXPECT_TRUE(rig.ctrl->runner().machine().latch().latched()) << "the refused abort reset nothing";
}

constexpr Fault kFaults[] = {
    {"estop", "estop press", "Fault/EStop", "e-stop", "estop release", WayOut::resume},
    {"pedal_release", "pedal release", "Fault/SafeHold", "pedal", "pedal press", WayOut::resume},
    {"falcon_unplug", "unplug-haptic", "Fault/SafeHold", "", "", WayOut::abort},
    {"falcon_replug", "unplug-haptic", "Fault/SafeHold", "", "replug-haptic", WayOut::resume, Reconnects::haptic},
    {"can_silence", "can-silence on", "Fault/ControlledStop", "", "can-silence off", WayOut::resume},
    {"arm_link_drop", "drop-arm", "Fault/ControlledStop", "", "restore-arm", WayOut::resume, Reconnects::arm},
    {"arm_error", "arm-error", "Fault/ControlledStop", "", "", WayOut::resume},
};
constexpr Phase kPhases[] = {{"incision", "Incision/Approach"},
                             {"puncture", "Puncture/Inserting"},
                             {"navigation", "Navigation/Teleop"},
                             {"retraction", "Retraction/Withdrawing"}};

std::vector<Case> all_cases() {
  std::vector<Case> v;
  for (const Fault& f : kFaults)
    for (const Phase& p : kPhases) v.push_back({f, p});
  return v;
}

INSTANTIATE_TEST_SUITE_P(Sim, Recovery, ::testing::ValuesIn(all_cases()), [](const ::testing::TestParamInfo<Case>& i) {
  return std::string(i.param.fault.name) + "_in_" + i.param.phase.name;
});

}  // namespace
}  // namespace pcnl
