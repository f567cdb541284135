// The Meca500 backend's own contract, run against both its transports: the in-process
// simulation (virtual time) and the TCP driver talking to the meca500-sim emulator over loopback
// (real time; rigs in meca500_rigs.hpp). The same cases on both: lifecycle, stop and the paused
// robot, the robot's error state and its reset, a lost link, frozen monitoring, queued moves,
// and a second client refused. What every arm backend owes (the fake too) is the arm
// interface's suite, test_arm_contract.cpp (servoing and hold moved there).
#include <cmath>
#include <memory>
#include <string>

#include <gtest/gtest.h>

#include "test/hal/meca500_rigs.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal::meca500 {
namespace {

using rigs::Rig;
using rigs::SimRig;
using rigs::TcpRig;

class Meca500ArmContract : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (std::string(GetParam()) == "sim") rig_ = std::make_unique<SimRig>();
    else rig_ = std::make_unique<TcpRig>();
    ASSERT_TRUE(rig_->ready()) << "the meca500-sim emulator did not start";
    arm_ = rig_->make_arm();
  }
  /// Ticks at 1 kHz for `seconds`, sending `cmd`; returns the last read status.
  ReadStatus tick(double seconds, const ArmCommand& cmd) {
    for (double t = 0; t < seconds; t += 0.001) {
      arm_->read(sample_);
      arm_->write(cmd);
      rig_->pass(0.001);
    }
    return arm_->read(sample_);
  }
  void bring_up() {
    ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
    ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();
  }
  std::unique_ptr<Rig> rig_;
  std::unique_ptr<Meca500Arm> arm_;
  ArmSample sample_;
};

TEST_P(Meca500ArmContract, LifecycleConnectsActivatesHomesAndDeactivates) {
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  EXPECT_NE(arm_->read(sample_), ReadStatus::disconnected);
  EXPECT_FALSE(sample_.activated);
  ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  EXPECT_EQ(arm_->read(sample_) == ReadStatus::ok || arm_->read(sample_) == ReadStatus::no_new_sample, true);
  EXPECT_TRUE(sample_.activated);
  EXPECT_TRUE(sample_.homed);
  EXPECT_GT(sample_.stamp_ns, 0);
  ASSERT_EQ(arm_->deactivate(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  arm_->read(sample_);
  EXPECT_FALSE(sample_.activated);
  EXPECT_EQ(arm_->cleanup(), HalStatus::ok);
  EXPECT_EQ(arm_->read(sample_), ReadStatus::disconnected);
}

TEST_P(Meca500ArmContract, StopClearsMotionAndALostStreamStopsTheRobot) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 1.0;
  tick(0.2, c);
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  tick(0.2, stop);
  const double at = sample_.measured_js[0];
  tick(0.3, stop);
  EXPECT_NEAR(sample_.measured_js[0], at, 1e-4) << "still moving after stop";
  EXPECT_TRUE(arm_->state().flags().paused) << "ClearMotion pauses the robot";
  EXPECT_EQ(arm_->reset_fault(), HalStatus::ok) << arm_->last_error();  // ResumeMotion
  EXPECT_FALSE(arm_->state().flags().paused);
}

TEST_P(Meca500ArmContract, TheRobotsErrorStateIsReportedAndResetRecovers) {
  bring_up();
  rig_->fault("error");
  rig_->pass(0.05);
  EXPECT_EQ(arm_->read(sample_), ReadStatus::error);
  EXPECT_TRUE(sample_.in_error);
  ASSERT_EQ(arm_->reset_fault(), HalStatus::ok) << arm_->last_error();
  rig_->pass(0.02);
  EXPECT_NE(arm_->read(sample_), ReadStatus::error);
  EXPECT_FALSE(sample_.in_error);
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[1] = 0.05;
  tick(0.8, c);
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "no motion after the reset";
}

TEST_P(Meca500ArmContract, ALostLinkOrFrozenMonitoringIsDisconnected) {
  bring_up();
  rig_->fault("freeze on");
  ArmCommand hold;
  EXPECT_EQ(tick(0.4, hold), ReadStatus::disconnected) << "no monitoring for 0.25 s";
  rig_->fault("freeze off");
  arm_->transport().close();  // give the emulator a moment to see this client go
  rig_->pass(0.05);
  arm_ = rig_->make_arm();  // a fresh robot for the drop case
  bring_up();
  rig_->fault("drop");
  EXPECT_EQ(tick(0.05, hold), ReadStatus::disconnected);
  EXPECT_NE(arm_->write(hold), WriteStatus::ok);
}

TEST_P(Meca500ArmContract, AStuckJointKeepsReportingWhereItIs) {
  // The HAL reports the truth; the joint-divergence interlock above it decides.
  bring_up();
  rig_->fault("stick 1");
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 0.1;
  c.servo_jp[1] = 0.05;
  EXPECT_NE(tick(0.8, c), ReadStatus::disconnected);
  EXPECT_NEAR(sample_.measured_js[0], 0.0, 1e-6) << "the stuck joint moved";
  EXPECT_NEAR(sample_.measured_js[1], 0.05, 0.003) << "the others follow";
}

TEST_P(Meca500ArmContract, DelayedRepliesLongerThanTheMonitoringTimeoutAreADisconnectThenRecover) {
  if (!rig_->supports("delay")) GTEST_SKIP() << "reply delay is not supported by the in-process backend";
  bring_up();
  // A 5 s delay: from 0.25 s after the last cycle on, the link must read as down; no timing
  // window to hit, so a busy host cannot make this flaky.
  rig_->fault("delay 5000");
  ArmCommand hold;
  bool down = false;
  for (int k = 0; k < 3000 && !down; ++k) down = tick(0.001, hold) == ReadStatus::disconnected;
  EXPECT_TRUE(down) << "no monitoring cycle for more than 0.25 s was not a disconnect";
  rig_->fault("delay 0");
  bool back = false;
  for (int k = 0; k < 3000 && !back; ++k) back = tick(0.001, hold) != ReadStatus::disconnected;
  EXPECT_TRUE(back) << "the stream came back";
}

TEST_P(Meca500ArmContract, QueuedMovesReportTheirCheckpoints) {
  bring_up();
  ArmCommand m;
  m.mode = ArmMode::move_jp;
  m.goal = kin::Joints::Zero();
  m.goal[0] = 0.2;
  m.checkpoint = 7;
  tick(0.05, m);  // written every tick, queued once
  EXPECT_NE(sample_.checkpoint, 7u) << "reached before it could move";
  m.goal[0] = 0.25;  // same id: ignored
  tick(2.0, m);
  EXPECT_EQ(sample_.checkpoint, 7u);
  EXPECT_NEAR(sample_.measured_js[0], 0.2, 1e-5);
  m.checkpoint = 8;
  tick(2.0, m);
  EXPECT_EQ(sample_.checkpoint, 8u);
  EXPECT_NEAR(sample_.measured_js[0], 0.25, 1e-5);
}

TEST_P(Meca500ArmContract, PauseKeepsTheQueueAndResumeFinishesIt) {
  bring_up();
  ArmCommand m;
  m.mode = ArmMode::move_jp;
  m.goal = kin::Joints::Zero();
  m.goal[1] = 0.3;
  m.checkpoint = 1;
  tick(0.1, m);
  ASSERT_EQ(arm_->pause_motion(), WriteStatus::ok);
  tick(0.1, m);
  const double at = sample_.measured_js[1];
  tick(0.3, m);
  EXPECT_TRUE(sample_.paused);
  EXPECT_NEAR(sample_.measured_js[1], at, 1e-6) << "moved while paused";
  ASSERT_EQ(arm_->resume_motion(), WriteStatus::ok);
  tick(2.5, m);
  EXPECT_EQ(sample_.checkpoint, 1u);
  EXPECT_NEAR(sample_.measured_js[1], 0.3, 1e-5);
}

TEST_P(Meca500ArmContract, ALostLinkIsADeviceErrorAndTheLifecycleReconnects) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[0] = 0.3;
  tick(0.1, c);  // moving when the link drops
  rig_->fault("drop");
  EXPECT_EQ(tick(0.05, c), ReadStatus::disconnected);
  EXPECT_EQ(arm_->lifecycle(), Lifecycle::error);
  ASSERT_EQ(arm_->cleanup(), HalStatus::ok);
  ASSERT_EQ(arm_->configure(), HalStatus::ok) << arm_->last_error();
  ASSERT_EQ(arm_->activate(), HalStatus::ok) << arm_->last_error();  // ClearMotion + ResumeMotion
  tick(1.5, c);
  EXPECT_NEAR(sample_.measured_js[0], 0.3, 0.003) << "no servoing after reconnecting";
}

/// Cases only the in-process backend can show (allocation counting needs one thread).
class SimulatedArm : public Meca500ArmContract {};

TEST_P(SimulatedArm, TheTickNeverAllocates) {
  bring_up();
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  tick(0.2, c);  // warm up: buffers reach their working size
  pcnl::testing::ThreadAllocationScope scope;
  for (int k = 0; k < 2000; ++k) {
    c.servo_jp[0] = 0.1 * std::sin(k * 0.003);
    arm_->read(sample_);
    arm_->write(c);
    rig_->pass(0.001);  // the simulated robot and its monitoring stream run here too
  }
  EXPECT_EQ(scope.count(), 0u);
}

TEST_P(Meca500ArmContract, ASecondClientIsRefused) {
  rig_->fault("busy");
  EXPECT_EQ(arm_->configure(), HalStatus::failed);
  EXPECT_NE(std::string(arm_->last_error()).find("another client"), std::string::npos) << arm_->last_error();
}

INSTANTIATE_TEST_SUITE_P(InProcess, SimulatedArm, ::testing::Values("sim"), [](const auto& p) { return std::string(p.param); });
INSTANTIATE_TEST_SUITE_P(Backends, Meca500ArmContract, ::testing::Values("sim", "tcp"),
                         [](const auto& p) { return std::string(p.param); });

}  // namespace
}  // namespace pcnl::hal::meca500
