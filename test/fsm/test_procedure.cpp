// The procedure machine on the scripted fake HAL, driven only through the library's stepping
// API: a full walk from Boot to the end of Retraction with every "why not yet" on the way,
// pause and resume with history, abort before and after the tool is inside, device loss,
// console e-stop, and zero heap allocations per dispatch and per tick.
#include <cstring>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/alloc_counter.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::fsm {
namespace {

using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;
using M = ProcedureMachine;

std::string path(const ProcedureEnv& env) { return env.runner.status().path.data(); }
std::string why(const ProcedureEnv& env) { return env.runner.status().why_not.data(); }

void expect_refused(const CommandResult& r, const std::string& text) {
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(std::string(r.message()).find(text), std::string::npos) << "message: " << r.message();
}

TEST(ProcedureWalk, StepsFromBootToTheEndOfRetraction) {
  ProcedureEnv env;
  // GIVEN a box whose devices are still down
  env.runner.start();
  env.tick();
  EXPECT_EQ(path(env), "Boot/Connecting");
  EXPECT_EQ(why(env), "waiting for devices to come up: haptic, arm, safety_node");
  expect_refused(env.runner.step(), "waiting for devices");

  // WHEN they come up THEN Standby, which lists what the first step still needs
  env.bring_up();
  EXPECT_EQ(path(env), "Standby");
  expect_refused(env.runner.step(), "no plan loaded");
  expect_refused(env.runner.select_plan(0), "select: no plan loaded");
  ASSERT_TRUE(env.runner.load_plan(3).accepted);
  expect_refused(env.runner.step(), "no path selected: select-path 0 to 2");
  expect_refused(env.runner.select_plan(3), "expected a candidate from 0 to 2, found 3");
  ASSERT_TRUE(env.runner.select_plan(2).accepted);
  expect_refused(env.runner.step(), "no verified registration");
  ASSERT_TRUE(env.runner.set_registration({env.entry, false}).accepted);
  env.node.sample().pedal_enable = false;
  env.tick();
  expect_refused(env.runner.step(), "press the enable pedal");
  env.node.sample().pedal_enable = true;
  env.tick();
  EXPECT_EQ(why(env), "");

  // Incision: the robot brings the tool to the stand-off pose, then waits for the surgeon
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Procedure/Incision/Approach");
  env.tick();
  expect_refused(env.runner.step(), "still moving to the stand-off pose");
  ASSERT_GT(env.tick_until([&] { return env.in(&M::await_incision); }, 5000), 0);
  env.tick();  // the snapshot reads what the previous tick sent
  const kin::Vec3 standoff = env.entry - env.motion.standoff * env.axis;
  EXPECT_LT((env.runner.snapshot().tip_measured - standoff).norm(), 1e-6);
  EXPECT_FALSE(env.runner.machine().tool_inside());

  // Puncture (autonomous): in through the entry point to the calyx
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Procedure/Puncture/Inserting");
  env.tick();
  EXPECT_EQ(env.arm.command().mode, hal::ArmMode::servo_jp);
  expect_refused(env.runner.step(), "has not reached the calyx");
  ASSERT_GT(env.tick_until([&] { return env.in(&M::at_calyx); }, 10000), 0);
  env.tick();
  EXPECT_TRUE(env.runner.machine().tool_inside());
  const kin::Vec3 calyx = env.entry + env.motion.calyx_depth * env.axis;
  EXPECT_LT((env.runner.snapshot().tip_measured - calyx).norm(), 1e-6);

  // Navigation: the clutch aligns first, then RCM-constrained teleop with a guidance force
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Procedure/Navigation/Aligning");
  expect_refused(env.runner.step(), "aligning");
  ASSERT_GT(env.tick_until([&] { return env.in(&M::teleop); }, 100), 0);
  for (int k = 0; k < 500; ++k) {
    const TickReport r = env.tick();
    ASSERT_TRUE(r.setpoint_sent && r.force_sent) << "tick " << k;
    ASSERT_LT(env.runner.snapshot().rcm_deviation, 1e-6);
  }
  EXPECT_FALSE(env.haptic.command().servo_cf.isZero());

  // Retraction: back out along the path to the stand-off pose, RCM released
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Procedure/Retraction/Withdrawing");
  expect_refused(env.runner.step(), "still being withdrawn");
  ASSERT_GT(env.tick_until([&] { return env.in(&M::complete); }, 10000), 0);
  env.tick();
  EXPECT_FALSE(env.runner.machine().tool_inside());
  EXPECT_LT((env.runner.snapshot().tip_measured - standoff).norm(), 1e-6);
  EXPECT_TRUE(env.haptic.command().servo_cf.isZero());

  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Standby");
  EXPECT_EQ(env.runner.machine().completed_procedures(), 1u);
  expect_refused(env.runner.step(), "no path selected");
  EXPECT_EQ(env.runner.status().trips, 0u) << "an interlock tripped during a clean walk";
}

TEST(ProcedureWalk, TeleopPunctureAlignsBeforeInsertingAndNeedsThePedal) {
  ProcedureEnv env(PunctureMode::teleop);
  ASSERT_TRUE(env.walk_to(Place::puncture_aligning));
  EXPECT_EQ(path(env), "Procedure/Puncture/Aligning");
  // GIVEN the pedal released WHEN the clutch reports aligned THEN no engagement, and no trip
  env.node.sample().pedal_enable = false;
  env.motion.auto_align = true;
  for (int k = 0; k < 20; ++k) env.tick();
  EXPECT_EQ(path(env), "Procedure/Puncture/Aligning");
  EXPECT_EQ(env.runner.status().latched, 0u);
  EXPECT_NE(why(env).find("aligning"), std::string::npos);
  // WHEN pressed THEN teleop insertion starts
  env.node.sample().pedal_enable = true;
  ASSERT_GT(env.tick_until([&] { return env.in(&M::inserting); }, 20), 0);
  EXPECT_EQ(env.runner.machine().motion_mode(), MotionMode::insert_teleop);
}

TEST(PauseResume, ResumeReturnsToThePhaseAndSubStateItLeft) {
  for (Place p :
       {Place::approach, Place::await_incision, Place::inserting, Place::at_calyx, Place::withdrawing, Place::complete}) {
    ProcedureEnv env;
    ASSERT_TRUE(env.walk_to(p));
    const std::string before = path(env);
    ASSERT_TRUE(env.runner.hold().accepted) << before;
    EXPECT_EQ(path(env), "Paused");
    const TickReport r = env.tick();
    EXPECT_FALSE(r.setpoint_sent);
    EXPECT_EQ(env.arm.command().mode, hal::ArmMode::hold);
    expect_refused(env.runner.step(), "paused: resume");
    ASSERT_TRUE(env.runner.resume().accepted);
    EXPECT_EQ(path(env), before);
  }
}

TEST(PauseResume, TeleopResumesThroughTheClutchNeverWithAJump) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::teleop));
  ASSERT_TRUE(env.runner.hold().accepted);
  ASSERT_TRUE(env.runner.resume().accepted);
  EXPECT_EQ(path(env), "Procedure/Navigation/Aligning");
  ASSERT_GT(env.tick_until([&] { return env.in(&M::teleop); }, 20), 0);
}

TEST(PauseResume, ResumeIntoMotionNeedsThePedalAndTheDevices) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::approach));
  ASSERT_TRUE(env.runner.hold().accepted);
  env.node.sample().pedal_enable = false;
  env.tick();
  expect_refused(env.runner.resume(), "press the enable pedal");
  env.node.sample().pedal_enable = true;
  env.tick();
  ASSERT_TRUE(env.runner.resume().accepted);
  EXPECT_EQ(path(env), "Procedure/Incision/Approach");
}

TEST(Abort, BeforeTheToolIsInsideGoesToSafeHoldThenStandby) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::await_incision));
  ASSERT_TRUE(env.runner.abort().accepted);
  EXPECT_EQ(path(env), "Fault/SafeHold");
  EXPECT_EQ(env.runner.machine().fault_cause(), FaultCause::abort);
  env.tick();
  EXPECT_EQ(env.arm.command().mode, hal::ArmMode::hold);
  ASSERT_TRUE(env.runner.reset().accepted);
  EXPECT_EQ(path(env), "Standby");
}

TEST(Abort, OnceInsideRetractsFromAnyPhaseOrFromPaused) {
  for (Place p : {Place::inserting, Place::at_calyx, Place::navigation_aligning, Place::teleop, Place::paused_inside}) {
    ProcedureEnv env;
    ASSERT_TRUE(env.walk_to(p));
    ASSERT_TRUE(env.runner.abort().accepted) << to_string(p);
    EXPECT_EQ(path(env), "Procedure/Retraction/Withdrawing") << to_string(p);
    expect_refused(env.runner.abort(), "already retracting");
    ASSERT_GT(env.tick_until([&] { return env.in(&M::complete); }, 10000), 0) << to_string(p);
  }
}

TEST(Devices, LosingOneInStandbyReturnsToConnectingAndInAProcedureStopsTheArm) {
  ProcedureEnv env;
  env.bring_up();
  ASSERT_EQ(env.haptic.deactivate(), hal::HalStatus::ok);
  env.tick();
  EXPECT_EQ(path(env), "Boot/Connecting");
  EXPECT_EQ(why(env), "waiting for devices to come up: haptic");
  ASSERT_EQ(env.haptic.activate(), hal::HalStatus::ok);
  env.tick();
  EXPECT_EQ(path(env), "Standby");

  ProcedureEnv env2;
  ASSERT_TRUE(env2.walk_to(Place::teleop));
  env2.arm.inject_error("motor fault");
  const TickReport r = env2.tick();
  EXPECT_EQ(path(env2), "Fault/ControlledStop");
  EXPECT_EQ(env2.runner.machine().fault_cause(), FaultCause::device_down);
  EXPECT_FALSE(r.setpoint_sent);
  EXPECT_TRUE(env2.haptic.command().servo_cf.isZero());
  // The arm comes back; the reset returns to Paused, from where the procedure can go on.
  ASSERT_EQ(env2.arm.cleanup(), hal::HalStatus::ok);
  ASSERT_EQ(env2.arm.configure(), hal::HalStatus::ok);
  ASSERT_EQ(env2.arm.activate(), hal::HalStatus::ok);
  env2.tick();
  ASSERT_TRUE(env2.runner.reset().accepted) << env2.runner.reset().message();
  EXPECT_EQ(path(env2), "Paused");
  ASSERT_TRUE(env2.runner.resume().accepted);
  EXPECT_EQ(path(env2), "Procedure/Navigation/Aligning");
  // The clutch does not engage with the pedal held through the fault: a fresh press is needed.
  for (int k = 0; k < 20; ++k) env2.tick();
  EXPECT_EQ(path(env2), "Procedure/Navigation/Aligning");
  EXPECT_NE(why(env2).find("release and press the enable pedal again"), std::string::npos) << why(env2);
  env2.node.sample().pedal_enable = false;
  env2.tick();
  env2.node.sample().pedal_enable = true;
  ASSERT_GT(env2.tick_until([&] { return env2.in(&M::teleop); }, 20), 0);
}

TEST(Devices, AFalconLostMidProcedureTakesItsHeartbeatsReactionAndResumeWaitsForIt) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::teleop));
  ASSERT_EQ(env.haptic.deactivate(), hal::HalStatus::ok);
  env.tick();
  EXPECT_EQ(path(env), "Fault/SafeHold") << "heartbeat_haptic is configured safe_hold";
  EXPECT_EQ(env.runner.machine().fault_cause(), FaultCause::device_down);
  // Reset does not need the device (power may be needed to bring it back); resume does.
  ASSERT_TRUE(env.runner.reset().accepted);
  EXPECT_EQ(path(env), "Paused");
  expect_refused(env.runner.resume(), "resume: devices not up: haptic");
  // GIVEN a fault in progress WHEN a device with a more severe reaction goes down THEN escalate
  ProcedureEnv env2;
  ASSERT_TRUE(env2.walk_to(Place::safe_hold));
  env2.arm.inject_error("joint 3 encoder");
  env2.tick();
  EXPECT_EQ(path(env2), "Fault/ControlledStop");
}

TEST(Power, RequestedWhileConnectingSoTheArmCanActivateAndCutUntilResetAfterAStop) {
  ProcedureEnv env;
  // GIVEN only the node up with the chain closed THEN power is requested (the Meca500 needs it)
  ASSERT_EQ(env.node.configure(), hal::HalStatus::ok);
  ASSERT_EQ(env.node.activate(), hal::HalStatus::ok);
  hal::SafetyNodeSample& n = env.node.sample();
  n.operational = n.estop_ok = n.power_feedback = n.pedal_enable = true;
  env.runner.start();
  env.tick();
  EXPECT_EQ(path(env), "Boot/Connecting");
  EXPECT_TRUE(env.node.command().enable_request);
  // WHEN the chain opens while connecting THEN EStop, power off
  n.estop_ok = false;
  env.tick();
  EXPECT_EQ(path(env), "Fault/EStop");
  EXPECT_FALSE(env.node.command().enable_request);
  n.estop_ok = true;
  env.tick();
  ASSERT_TRUE(env.runner.reset().accepted);
  EXPECT_EQ(path(env), "Boot/Connecting");

  // GIVEN a controlled stop that has stopped WHEN the arm creeps afterwards THEN power stays off
  ProcedureEnv stop;
  ASSERT_TRUE(stop.walk_to(Place::teleop));
  stop.tick_duration = 2e-3;  // tick_overrun: controlled_stop
  stop.tick();
  EXPECT_EQ(path(stop), "Fault/ControlledStop");
  stop.tick();
  EXPECT_FALSE(stop.node.command().enable_request);
  stop.arm.follow_setpoints(false);
  stop.arm.sample().measured_jv[4] = 0.01;
  for (int k = 0; k < 10; ++k) {
    stop.tick();
    EXPECT_FALSE(stop.node.command().enable_request) << "tick " << k;
  }
  stop.arm.sample().measured_jv[4] = 0.0;
  stop.tick_duration = 100e-6;
  stop.tick();
  ASSERT_TRUE(stop.runner.reset().accepted);
  stop.tick();
  EXPECT_TRUE(stop.node.command().enable_request) << "power returns after the reset";
}

TEST(Abort, AnAbortedProcedureNeverResumesEvenAfterTheFaultEscalates) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::safe_hold));
  ASSERT_TRUE(env.runner.estop().accepted);
  EXPECT_EQ(path(env), "Fault/EStop");
  ASSERT_TRUE(env.runner.reset().accepted);
  EXPECT_EQ(path(env), "Standby");
}

TEST(Console, PunctureModeChangesOnlyInStandby) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::standby));
  ASSERT_TRUE(env.runner.set_puncture_mode(PunctureMode::teleop).accepted);
  ASSERT_TRUE(env.runner.set_puncture_mode(PunctureMode::autonomous).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  env.tick();
  expect_refused(env.runner.set_puncture_mode(PunctureMode::teleop), "only in Boot or Standby");
  EXPECT_EQ(env.runner.machine().puncture_mode(), PunctureMode::autonomous);
}

TEST(Console, EstopFromAnyStateDropsPowerAndResetReturns) {
  for (Place p : {Place::standby, Place::approach, Place::teleop, Place::paused_inside, Place::safe_hold}) {
    ProcedureEnv env;
    ASSERT_TRUE(env.walk_to(p));
    ASSERT_TRUE(env.runner.estop().accepted);
    EXPECT_EQ(path(env), "Fault/EStop") << to_string(p);
    env.tick();
    EXPECT_EQ(env.arm.command().mode, hal::ArmMode::stop);
    EXPECT_FALSE(env.node.command().enable_request);
    ASSERT_TRUE(env.runner.reset().accepted);
    EXPECT_NE(path(env).rfind("Fault", 0), 0u) << to_string(p);
    env.tick();
    EXPECT_TRUE(env.node.command().fault_ack) << "the reset acknowledges the node's faults";
  }
}

TEST(Console, PlansAndRegistrationChangeOnlyOutsideAProcedure) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::approach));
  expect_refused(env.runner.load_plan(2), "only in Boot or Standby");
  expect_refused(env.runner.select_plan(0), "only in Boot or Standby");
  expect_refused(env.runner.set_registration({env.entry, false}), "only in Boot or Standby");
  expect_refused(env.runner.resume(), "nothing is paused");
  expect_refused(env.runner.reset(), "not in Fault");
}

TEST(ProcedureRealTime, DispatchAndTickPerformZeroHeapAllocations) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::teleop));
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 200; ++k) {
    // transitions with history, refusals with their texts, status
    ASSERT_TRUE(env.runner.hold().accepted);
    const CommandResult r = env.runner.step();
    ASSERT_TRUE(!r.accepted && std::strstr(r.message(), "paused"));  // no std::string: no heap
    ASSERT_TRUE(env.runner.resume().accepted);
    env.tick();
    (void)env.runner.status();
  }
  for (int k = 0; k < 1000; ++k) env.tick();
  for (int k = 0; k < 20; ++k) {
    // a trip, its escalation, a refused and an accepted reset, a device lost and back
    env.node.sample().pedal_enable = false;
    env.tick();
    env.tick_duration = 2e-3;
    env.tick();
    EXPECT_FALSE(env.runner.reset().accepted);
    env.node.sample().pedal_enable = true;
    env.tick_duration = 100e-6;
    env.tick();
    ASSERT_EQ(env.haptic.deactivate(), hal::HalStatus::ok);
    env.tick();
    ASSERT_EQ(env.haptic.activate(), hal::HalStatus::ok);
    env.tick();
    ASSERT_TRUE(env.runner.reset().accepted) << env.runner.status().path.data();
    env.node.sample().pedal_enable = false;
    env.tick();
    env.node.sample().pedal_enable = true;
    env.tick();
    ASSERT_TRUE(env.runner.resume().accepted) << env.runner.status().path.data();
    for (int j = 0; j < 20; ++j) env.tick();
  }
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_TRUE(env.in(&M::teleop)) << env.runner.status().path.data();
}

}  // namespace
}  // namespace pcnl::fsm
