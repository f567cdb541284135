// The HAL's shared lifecycle (every transition, allowed or not, and failures into `error`) and
// the scripted fakes the callers' tests rely on: scripted reads, persistent statuses, the
// command log, lifecycle fault injection, and the arm that follows its setpoints.
#include <gtest/gtest.h>

#include "hal/fake/fake_devices.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal {
namespace {

using fake::FakeArm;
using fake::FakeHaptic;
using fake::FakeSafetyNode;
using fake::LifecycleOp;

TEST(HalLifecycle, FollowsConfigureActivateDeactivateCleanup) {
  FakeHaptic d;
  EXPECT_EQ(d.lifecycle(), Lifecycle::unconfigured);
  EXPECT_EQ(d.activate(), HalStatus::invalid_state);
  EXPECT_EQ(d.deactivate(), HalStatus::invalid_state);
  EXPECT_EQ(d.cleanup(), HalStatus::invalid_state);
  EXPECT_EQ(d.configure(), HalStatus::ok);
  EXPECT_EQ(d.lifecycle(), Lifecycle::inactive);
  EXPECT_EQ(d.configure(), HalStatus::invalid_state);
  EXPECT_EQ(d.activate(), HalStatus::ok);
  EXPECT_EQ(d.lifecycle(), Lifecycle::active);
  EXPECT_EQ(d.cleanup(), HalStatus::invalid_state) << "cleanup only from inactive or error";
  EXPECT_EQ(d.deactivate(), HalStatus::ok);
  EXPECT_EQ(d.activate(), HalStatus::ok) << "activate ⇄ deactivate";
  EXPECT_EQ(d.deactivate(), HalStatus::ok);
  EXPECT_EQ(d.cleanup(), HalStatus::ok);
  EXPECT_EQ(d.lifecycle(), Lifecycle::unconfigured);
  EXPECT_EQ(d.id(), DeviceId::haptic);
}

TEST(HalLifecycle, AFailureLandsInErrorWithItsReasonAndCleanupRecovers) {
  FakeArm arm;
  arm.fail_next(LifecycleOp::configure, "no route to 192.168.0.100");
  EXPECT_EQ(arm.configure(), HalStatus::failed);
  EXPECT_EQ(arm.lifecycle(), Lifecycle::error);
  EXPECT_STREQ(arm.last_error(), "no route to 192.168.0.100");
  EXPECT_EQ(arm.activate(), HalStatus::invalid_state);
  EXPECT_EQ(arm.cleanup(), HalStatus::ok);
  EXPECT_EQ(arm.configure(), HalStatus::ok);
  EXPECT_STREQ(arm.last_error(), "");
  arm.fail_next(LifecycleOp::activate, "homing failed");
  EXPECT_EQ(arm.activate(), HalStatus::failed);
  EXPECT_EQ(arm.lifecycle(), Lifecycle::error);
  ArmSample s;
  EXPECT_EQ(arm.read(s), ReadStatus::error);
}

TEST(FakeDevices, ReadsFollowTheScriptThenTheSetSampleAndStatus) {
  FakeSafetyNode node;
  SafetyNodeSample s;
  EXPECT_EQ(node.read(s), ReadStatus::disconnected) << "not active";
  ASSERT_EQ(node.configure(), HalStatus::ok);
  ASSERT_EQ(node.activate(), HalStatus::ok);
  SafetyNodeSample a, b;
  a.stamp_ns = 10;
  a.estop_ok = true;
  b.stamp_ns = 20;
  ASSERT_TRUE(node.push(ReadStatus::ok, a));
  ASSERT_TRUE(node.push(ReadStatus::disconnected, b));
  EXPECT_EQ(node.read(s), ReadStatus::ok);
  EXPECT_EQ(s.stamp_ns, 10);
  EXPECT_TRUE(s.estop_ok);
  s = {};
  EXPECT_EQ(node.read(s), ReadStatus::disconnected);
  EXPECT_EQ(s.stamp_ns, 0) << "a disconnected read leaves the caller's sample alone";
  EXPECT_EQ(node.read(s), ReadStatus::ok) << "script empty: the set sample";
  EXPECT_EQ(s.stamp_ns, 20);
  node.set_read_status(ReadStatus::no_new_sample);
  EXPECT_EQ(node.read(s), ReadStatus::no_new_sample);
  for (int k = 0; k < FakeSafetyNode::kScriptCapacity; ++k) ASSERT_TRUE(node.push(ReadStatus::ok, a));
  EXPECT_FALSE(node.push(ReadStatus::ok, a)) << "a full script refuses, never grows";
}

TEST(FakeDevices, WritesAreLoggedAndDroppedWhenInactive) {
  FakeHaptic h;
  HapticCommand c;
  c.servo_cf = kin::Vec3(1, 2, 3);
  EXPECT_EQ(h.write(c), WriteStatus::dropped);
  EXPECT_EQ(h.writes(), 0);
  ASSERT_EQ(h.configure(), HalStatus::ok);
  ASSERT_EQ(h.activate(), HalStatus::ok);
  for (int k = 0; k < 300; ++k) {
    c.servo_cf.x() = k;
    ASSERT_EQ(h.write(c), WriteStatus::ok);
  }
  EXPECT_EQ(h.writes(), 300);
  EXPECT_EQ(h.command(0).servo_cf.x(), 299);
  EXPECT_EQ(h.command(255).servo_cf.x(), 44);
  h.set_write_status(WriteStatus::dropped);
  EXPECT_EQ(h.write(c), WriteStatus::dropped);
  EXPECT_EQ(h.writes(), 300);
}

TEST(FakeDevices, TheArmFollowsItsSetpointsWithoutAllocating) {
  FakeArm arm;
  ASSERT_EQ(arm.configure(), HalStatus::ok);
  ASSERT_EQ(arm.activate(), HalStatus::ok);
  arm.follow_setpoints(true, 1e-3);
  ArmCommand c;
  c.mode = ArmMode::servo_jp;
  c.servo_jp = kin::Joints::Constant(0.001);
  pcnl::testing::AllocationScope scope;
  ASSERT_EQ(arm.write(c), WriteStatus::ok);
  ArmSample s;
  ASSERT_EQ(arm.read(s), ReadStatus::ok);
  EXPECT_EQ(scope.count(), 0u);
  EXPECT_DOUBLE_EQ(s.measured_js[3], 0.001);
  EXPECT_NEAR(s.measured_jv[3], 1.0, 1e-12);
  c.mode = ArmMode::hold;
  ASSERT_EQ(arm.write(c), WriteStatus::ok);
  ASSERT_EQ(arm.read(s), ReadStatus::ok);
  EXPECT_DOUBLE_EQ(s.measured_js[3], 0.001);
  EXPECT_EQ(s.measured_jv[3], 0.0);
  EXPECT_EQ(arm.id(), DeviceId::arm);
  EXPECT_STREQ(to_string(ReadStatus::no_new_sample), "no_new_sample");
}

}  // namespace
}  // namespace pcnl::hal
