// The arm's contract (hal/arm.hpp), run against every arm backend (contract_rigs.cpp): the fake,
// the Meca500 driver on its simulated robot and over TCP to the emulator. servo_jp reaches a
// setpoint and hold keeps it; stop ends motion; move_jp queues once per checkpoint id and
// reports the id reached; the robot's own error state reads as `error` and reset_fault
// recovers it (a backend without reset_fault says not_supported: those cases skip). The
// lifecycle, statuses and timeouts are the device suite's (test_device_contract.cpp).
#include <gtest/gtest.h>

#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

using ArmContract = ContractTest<ArmRig>;

ArmCommand servo_to(int joint, double q, int joint2 = -1, double q2 = 0.0) {
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Zero();
  c.servo_jp[joint] = q;  // [rad]
  if (joint2 >= 0) c.servo_jp[joint2] = q2;
  return c;
}

ArmCommand move_to(int joint, double q, std::uint32_t checkpoint) {
  ArmCommand m;
  m.mode = ArmMode::move_jp;
  m.goal = kin::Joints::Zero();
  m.goal[joint] = q;  // [rad]
  m.checkpoint = checkpoint;
  return m;
}

TEST_P(ArmContract, ActiveMeansPoweredAndHomed) {
  ASSERT_TRUE(rig().bring_up());
  rig().ticks(0.02);
  EXPECT_TRUE(rig().sample().activated);
  EXPECT_TRUE(rig().sample().homed);
  EXPECT_FALSE(rig().sample().in_error);
}

TEST_P(ArmContract, ServoesToAJointTargetByStreamedSetpointsAndHolds) {
  // (moved from test_meca500_arm.cpp, assertions unchanged, now on every arm backend)
  ASSERT_TRUE(rig().bring_up());
  rig().run(rig().settle_time(), servo_to(0, 0.1, 4, -0.05));
  EXPECT_NEAR(rig().sample().measured_js[0], 0.1, 0.003) << "J1 did not reach its target";
  EXPECT_NEAR(rig().sample().measured_js[4], -0.05, 0.003);
  const ArmCommand hold;
  rig().run(0.3, hold);
  const double at = rig().sample().measured_js[0];
  rig().run(0.2, hold);
  EXPECT_NEAR(rig().sample().measured_js[0], at, 1e-4) << "hold moved the arm";
  EXPECT_NEAR(rig().sample().measured_jv.norm(), 0.0, 1e-3);
}

TEST_P(ArmContract, StopEndsTheMotion) {
  ASSERT_TRUE(rig().bring_up());
  rig().run(0.2, servo_to(1, 0.5));  // moving toward a far setpoint
  ArmCommand stop;
  stop.mode = ArmMode::stop;
  rig().run(0.2, stop);
  const double at = rig().sample().measured_js[1];
  EXPECT_NE(rig().run(0.3, stop), ReadStatus::disconnected);
  EXPECT_NEAR(rig().sample().measured_js[1], at, 1e-4) << "still moving after stop";
}

TEST_P(ArmContract, MoveJpQueuesOncePerCheckpointIdAndReportsItReached) {
  ASSERT_TRUE(rig().bring_up());
  rig().run(2.0, move_to(0, 0.2, 7));  // written every tick, queued once
  EXPECT_EQ(rig().sample().checkpoint, 7u);
  EXPECT_NEAR(rig().sample().measured_js[0], 0.2, 1e-5);
  rig().run(0.5, move_to(0, 0.25, 7));  // same id: not a new move
  EXPECT_NEAR(rig().sample().measured_js[0], 0.2, 1e-5) << "a repeated checkpoint id moved the arm";
  rig().run(2.0, move_to(0, 0.25, 8));
  EXPECT_EQ(rig().sample().checkpoint, 8u);
  EXPECT_NEAR(rig().sample().measured_js[0], 0.25, 1e-5);
}

TEST_P(ArmContract, ResetFaultOnAHealthyArmIsOkOrNotSupported) {
  ASSERT_TRUE(rig().bring_up());
  const HalStatus st = rig().dev().reset_fault();
  if (st == HalStatus::not_supported) GTEST_SKIP() << "reset_fault: not supported by this backend";
  EXPECT_EQ(st, HalStatus::ok) << rig().dev().last_error();
  EXPECT_NE(rig().ticks(0.05), ReadStatus::error);
}

TEST_P(ArmContract, TheRobotsErrorStateReadsAsErrorAndResetFaultRecovers) {
  ASSERT_TRUE(rig().bring_up());
  if (rig().robot_error() == HalStatus::not_supported) GTEST_SKIP() << "this backend has no robot-side error state";
  EXPECT_EQ(rig().ticks(0.05), ReadStatus::error);
  EXPECT_TRUE(rig().sample().in_error);
  const HalStatus st = rig().dev().reset_fault();
  if (st == HalStatus::not_supported) GTEST_SKIP() << "reset_fault: not supported by this backend";
  ASSERT_EQ(st, HalStatus::ok) << rig().dev().last_error();
  EXPECT_NE(rig().ticks(0.02), ReadStatus::error);
  EXPECT_FALSE(rig().sample().in_error);
  rig().run(rig().settle_time(), servo_to(1, 0.05));
  EXPECT_NEAR(rig().sample().measured_js[1], 0.05, 0.003) << "no motion after the reset";
}

INSTANTIATE_TEST_SUITE_P(Backends, ArmContract, ::testing::ValuesIn(arm_backends()), backend_name<ArmRig>);

}  // namespace
}  // namespace pcnl::hal::contract
