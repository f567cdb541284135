// Setup in the procedure machine (specs/registration.md §5.1, §5.2) on the scripted fake HAL,
// and the pure setup session (src/reg/setup_session.hpp): the state path through Setup, its
// guards' texts, history after Pause and Fault, the registration made suspect by an e-stop, and
// the session's record/still path without heap.
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "src/reg/setup_session.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/pivot_fixture.hpp"
#include "test/support/procedure_env.hpp"

namespace pcnl::fsm {
namespace {

using pcnl::testing::Place;
using pcnl::testing::ProcedureEnv;
using M = ProcedureMachine;

std::string path(const ProcedureEnv& env) { return env.runner.status().path.data(); }

void expect_refused(const CommandResult& r, const std::string& part) {
  EXPECT_FALSE(r.accepted);
  EXPECT_NE(std::string(r.message()).find(part), std::string::npos) << "refusal: " << r.message();
}

/// Standby (plan loaded and selected, the base-frame skip registered) → Setup/ToolCalibration.
void into_setup(ProcedureEnv& env) {
  ASSERT_TRUE(env.walk_to(Place::standby));
  ASSERT_TRUE(env.runner.command_signal(kSetup).accepted);
  env.tick();
}

TEST(SetupStates, GivenStandbyWhenSetupThenEachStepAdvancesOnlyOnceItsCheckPassedAndStepFromVerifiedReturnsToStandby) {
  ProcedureEnv env;
  into_setup(env);
  EXPECT_EQ(path(env), "Setup/ToolCalibration/Collecting");
  expect_refused(env.runner.step(), "calibrate add per pose (≥ 4, tilted two ways), then calibrate solve");
  expect_refused(env.runner.command_signal(kRegSolved), "only in Registration");
  ASSERT_TRUE(env.runner.command_signal(kCalibrated).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Setup/Registration/Touching");
  expect_refused(env.runner.step(), "register touch NAME for each fit fiducial");
  expect_refused(env.runner.command_signal(kVerified), "only in Verification");
  ASSERT_TRUE(env.runner.command_signal(kRegSolved).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Setup/Verification/Touching");
  expect_refused(env.runner.step(), "register verify NAME");
  ASSERT_TRUE(env.runner.command_signal(kVerified).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_EQ(path(env), "Standby");
  EXPECT_TRUE(env.runner.machine().registered());
  EXPECT_FALSE(env.runner.machine().registration_skipped());
}

TEST(SetupStates, GivenSetupWhenTheToolIsCalibratedAgainThenTheRegistrationStartsOver) {
  ProcedureEnv env;
  into_setup(env);
  ASSERT_TRUE(env.runner.command_signal(kCalibrated).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  ASSERT_TRUE(env.runner.command_signal(kRegSolved).accepted);
  // WHEN the calibration no longer holds (invalidated) THEN back to collecting, nothing solved
  ASSERT_TRUE(env.runner.command_signal(kCalReopen).accepted);
  EXPECT_EQ(path(env), "Setup/ToolCalibration/Collecting");
  EXPECT_FALSE(env.runner.machine().calibrated());
  EXPECT_FALSE(env.runner.machine().registration_solved());
}

TEST(SetupStates, GivenStandbyWhenSetupIsAskedWithoutThePedalOrOutsideStandbyThenItIsRefusedWithWhy) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::standby));
  env.node.sample().pedal_enable = false;
  env.tick();
  expect_refused(env.runner.command_signal(kSetup), "setup: press the enable pedal");
  ProcedureEnv in_proc;
  ASSERT_TRUE(in_proc.walk_to(Place::await_incision));
  expect_refused(in_proc.runner.command_signal(kSetup), "setup: only from Standby");
}

TEST(SetupStates, GivenRegistrationTouchingWhenHeldThenResumeReturnsToTheSameSubState) {
  ProcedureEnv env;
  into_setup(env);
  ASSERT_TRUE(env.runner.command_signal(kCalibrated).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  ASSERT_TRUE(env.runner.hold().accepted);
  EXPECT_EQ(path(env), "Paused");
  ASSERT_TRUE(env.runner.resume().accepted);
  EXPECT_EQ(path(env), "Setup/Registration/Touching");
  EXPECT_TRUE(env.runner.machine().calibrated()) << "what was recorded is kept";
}

TEST(SetupStates, GivenToolCalibrationSolvedWhenThePedalTripsThenResetAndResumeReturnIntoIt) {
  ProcedureEnv env;
  into_setup(env);
  ASSERT_TRUE(env.runner.command_signal(kCalibrated).accepted);
  EXPECT_EQ(path(env), "Setup/ToolCalibration/Solved");
  // WHEN the pedal is let go in Setup (motion needs it) THEN a fault
  env.node.sample().pedal_enable = false;
  env.tick();
  ASSERT_TRUE(env.in(&M::fault)) << path(env);
  env.node.sample().pedal_enable = true;
  env.tick();
  ASSERT_TRUE(env.runner.reset().accepted);
  env.tick();
  EXPECT_EQ(path(env), "Paused");
  // a fresh press after the fault, then resume: back where it was
  env.node.sample().pedal_enable = false;
  env.tick();
  env.node.sample().pedal_enable = true;
  env.tick();
  ASSERT_TRUE(env.runner.resume().accepted) << env.runner.status().why_not.data();
  EXPECT_EQ(path(env), "Setup/ToolCalibration/Solved");
}

TEST(SetupStates, GivenAVerifiedRegistrationWhenAnEstopHappensThenStandbysStepNeedsAFreshVerify) {
  ProcedureEnv env;
  into_setup(env);
  ASSERT_TRUE(env.runner.command_signal(kCalibrated).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  ASSERT_TRUE(env.runner.command_signal(kRegSolved).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  ASSERT_TRUE(env.runner.command_signal(kVerified).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  ASSERT_EQ(path(env), "Standby");
  ASSERT_TRUE(env.runner.select_plan(1).accepted);
  // WHEN the console e-stop is pressed and reset
  ASSERT_TRUE(env.runner.estop().accepted);
  env.tick();
  ASSERT_TRUE(env.runner.reset().accepted);
  env.tick();
  ASSERT_EQ(path(env), "Standby");
  ASSERT_TRUE(env.runner.select_plan(1).accepted);
  // THEN the step into the procedure is refused until `register verify` passes again
  EXPECT_TRUE(env.runner.machine().suspect());
  expect_refused(env.runner.step(), "suspect after an e-stop or collision");
  env.node.sample().pedal_enable = false;
  env.tick();
  env.node.sample().pedal_enable = true;
  env.tick();
  ASSERT_TRUE(env.runner.command_signal(kSetup).accepted);
  EXPECT_EQ(path(env), "Setup/Verification/Touching") << "setup goes straight to the one check touch";
  ASSERT_TRUE(env.runner.command_signal(kVerified).accepted);
  ASSERT_TRUE(env.runner.step().accepted);
  EXPECT_FALSE(env.runner.machine().suspect());
  reg::PathTre within;  // the predicted TRE along the path, as the System installs it (test_setup_guard.cpp)
  within.evaluated = true, within.max = 0.5e-3, within.limit = 2e-3;
  env.runner.set_path_tre(within);
  EXPECT_TRUE(env.runner.step().accepted) << env.runner.status().why_not.data();
  EXPECT_EQ(path(env), "Procedure/Incision/Approach");
}

TEST(SetupStates, GivenABaseFrameScenarioSkipWhenAnEstopHappensThenTheProcedureMayStartAsBefore) {
  ProcedureEnv env;
  ASSERT_TRUE(env.walk_to(Place::standby));
  ASSERT_TRUE(env.runner.estop().accepted);
  env.tick();
  ASSERT_TRUE(env.runner.reset().accepted);
  env.tick();
  ASSERT_TRUE(env.runner.select_plan(1).accepted);
  EXPECT_FALSE(env.runner.machine().suspect()) << "nothing was registered to suspect";
  env.node.sample().pedal_enable = false;  // a fresh press after the fault
  env.tick();
  env.node.sample().pedal_enable = true;
  env.tick();
  EXPECT_TRUE(env.runner.step().accepted) << env.runner.status().why_not.data();
}

TEST(SetupStates, GivenStandbyWithoutARegistrationWhenSteppedThenItSaysSetupFirst) {
  ProcedureEnv env;
  env.bring_up();
  ASSERT_TRUE(env.runner.load_plan(3).accepted);
  ASSERT_TRUE(env.runner.select_plan(1).accepted);
  expect_refused(env.runner.step(), "no verified registration: setup (tool calibration, registration, verification)");
}

// ============================================================================ the session

using reg::SetupSession;

reg::StillVerdict fed_still(SetupSession& s, const kin::Joints& q, const kin::Vec3& tip, std::int64_t& t, int ticks = 400,
                            double wobble = 0.0) {
  for (int k = 0; k < ticks; ++k) {
    t += 1'000'000;
    s.feed(t, q, tip + kin::Vec3(wobble * (k % 2), 0, 0));
  }
  return s.still();
}

SetupSession session_with_fiducials() {
  SetupSession s;
  s.set_limits(reg::CalibrationLimits{}, reg::RegistrationLimits{}, reg::StillRule{});
  const double pts[7][3] = {{60, 50, 0}, {-60, 50, 0}, {60, -50, 0}, {-60, -50, 0}, {0, 70, -40}, {0, -70, -40}, {10, 0, -60}};
  reg::SessionFiducial f[7];
  for (int k = 0; k < 7; ++k) {
    std::snprintf(f[k].name.data(), f[k].name.size(), k < 6 ? "F%d" : "C%d", k < 6 ? k + 1 : 1);
    f[k].image = 1e-3 * kin::Vec3(pts[k][0], pts[k][1], pts[k][2]);
    f[k].role = k < 6 ? reg::FiducialRole::fit : reg::FiducialRole::check;
  }
  s.set_fiducials(f, 7);
  return s;
}

TEST(SetupSession, GivenAToolHeldStillFor300MsThenItIsStillAndTheJointsAreTheWindowsMean) {
  SetupSession s;
  std::int64_t t = 0;
  const kin::Joints q = kin::Joints::Constant(0.3);
  const reg::StillVerdict v = fed_still(s, q, kin::Vec3(0.2, 0, 0.1), t);
  EXPECT_TRUE(v.still) << v.why.data();
  EXPECT_GE(v.samples, 10);
  EXPECT_NEAR((v.q_mean - q).norm(), 0.0, 1e-12);
}

TEST(SetupSession, GivenAToolHeldOnly100MsOrCreepingThenNotStillWithWhy) {
  SetupSession s;
  std::int64_t t = 0;
  reg::StillVerdict v = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t, 100);
  EXPECT_FALSE(v.still);
  EXPECT_NE(std::string(v.why.data()).find("held for 99 ms (need 300 ms)"), std::string::npos) << v.why.data();
  // 0.2 mm of shake over the window: far above 0.2 mm/s
  v = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t, 400, 0.2e-3);
  EXPECT_FALSE(v.still);
  EXPECT_NE(std::string(v.why.data()).find("the tip moves"), std::string::npos) << v.why.data();
}

TEST(SetupSession, GivenTooFewPosesOrNotStillThenCalibrationIsRefusedWithTheGuardText) {
  SetupSession s = session_with_fiducials();
  std::int64_t t = 0;
  reg::StillVerdict moving = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t, 400, 1e-3);
  reg::SessionReply r = s.add_pose(moving, reg::FlangePose{}, t);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(std::string(r.text.data()).find("calibrate add: not still"), std::string::npos) << r.text.data();
  const reg::StillVerdict still = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t);
  ASSERT_TRUE(s.add_pose(still, reg::FlangePose{}, t).ok);
  ASSERT_TRUE(s.add_pose(still, reg::FlangePose{}, t).ok);
  r = s.can_solve_calibration();
  EXPECT_FALSE(r.ok);
  EXPECT_NE(std::string(r.text.data()).find("need ≥ 4 poses (have 2)"), std::string::npos) << r.text.data();
  r = s.drop_pose(5);
  EXPECT_NE(std::string(r.text.data()).find("expected a pose from 1 to 2"), std::string::npos) << r.text.data();
}

TEST(SetupSession, GivenTheRegistrationRowsOfTheGuardTableThenEachIsRefusedWithItsText) {
  SetupSession s = session_with_fiducials();
  std::int64_t t = 0;
  const reg::StillVerdict still = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t);
  auto has = [](const reg::SessionReply& r, const char* part) {
    EXPECT_FALSE(r.ok);
    EXPECT_NE(std::string(r.text.data()).find(part), std::string::npos) << r.text.data();
  };
  has(s.touch(0, still, kin::Vec3::Zero()), "no accepted tool calibration");
  reg::PivotResult ok;
  ok.status = reg::CalStatus::accepted;
  s.install_calibration(std::move(ok), kin::ToolFrame{});
  has(s.touch(17, still, kin::Vec3::Zero()), "fiducial unknown; the scenario has F1 (fit)");
  ASSERT_TRUE(s.touch(0, still, kin::Vec3(0.06, 0.05, 0)).ok);
  has(s.touch(0, still, kin::Vec3::Zero()), "already touched (register drop F1 first)");
  has(s.touch(6, still, kin::Vec3::Zero()), "a check fiducial");
  reg::StillVerdict moving = still;
  moving.still = false;
  std::snprintf(moving.why.data(), moving.why.size(), "not still: the tip moves 3.000 mm/s");
  has(s.touch(1, moving, kin::Vec3::Zero()), "not still");
  has(s.solve_registration(reg::TargetSet{}), "need ≥ 4 fit fiducials touched (have 1)");
  has(s.verify(6, still, kin::Vec3::Zero()), "not solved (register solve first)");
}

TEST(SetupSession, GivenTouchesOfAKnownTransformThenSolveAndVerifyPassAndAFarCheckIsRefused) {
  SetupSession s = session_with_fiducials();
  std::int64_t t = 0;
  const reg::StillVerdict still = fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t);
  reg::PivotResult ok;
  ok.status = reg::CalStatus::accepted;
  s.install_calibration(std::move(ok), kin::ToolFrame{});
  const kin::Mat3 r = Eigen::AngleAxisd(0.1, kin::Vec3(0.2, 0.3, 1).normalized()).toRotationMatrix();
  const kin::Vec3 shift(0.25, 0.01, 0.05);
  for (int k = 0; k < 6; ++k) ASSERT_TRUE(s.touch(k, still, r * s.fiducial(k).image + shift).ok);
  reg::TargetSet targets;
  targets.points.resize(3, 1);
  targets.points.col(0) = kin::Vec3(0, 0, -0.08);
  const reg::SessionReply solved = s.solve_registration(targets);
  ASSERT_TRUE(solved.ok) << solved.text.data();
  EXPECT_LT(s.registration().fre_rms, 1e-9);
  // a check touched 5 mm off: above max_check_error 2 mm
  const kin::Vec3 check = r * s.fiducial(6).image + shift;
  const reg::SessionReply far = s.verify(6, still, check + kin::Vec3(0.005, 0, 0));
  EXPECT_FALSE(far.ok);
  EXPECT_NE(std::string(far.text.data()).find("5.00 mm off > 2.0"), std::string::npos) << far.text.data();
  EXPECT_FALSE(s.verified());
  const reg::SessionReply near = s.verify(6, still, check + kin::Vec3(0.0003, 0, 0));
  ASSERT_TRUE(near.ok) << near.text.data();
  EXPECT_TRUE(s.verified());
  s.mark_suspect();
  EXPECT_FALSE(s.verified()) << "an e-stop: verify again";
}

TEST(SetupSession, GivenATickOfFeedingAndRecordingThenNoHeapIsUsed) {
  SetupSession s = session_with_fiducials();
  std::int64_t t = 0;
  fed_still(s, kin::Joints::Zero(), kin::Vec3::Zero(), t);  // warm
  pcnl::testing::AllocationScope scope;
  for (int k = 0; k < 2000; ++k) {  // more than the ring holds: it wraps
    t += 1'000'000;
    s.feed(t, kin::Joints::Constant(0.1), kin::Vec3(0.2, 0, 0.1));
  }
  const reg::StillVerdict v = s.still();
  const reg::SessionReply r = s.add_pose(v, reg::FlangePose{}, t);
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(scope.count(), 0u);
}

}  // namespace
}  // namespace pcnl::fsm
