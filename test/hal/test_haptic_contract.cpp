// The haptic device's contract (hal/haptic_device.hpp), run against every haptic backend
// (contract_rigs.cpp): the handle's position [m, device frame] and buttons are read back, the
// written force [N, device frame] is rendered, and deactivate leaves the outputs safe (no force).
// The lifecycle, statuses and timeouts are the device suite's (test_device_contract.cpp).
#include <gtest/gtest.h>

#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

using HapticContract = ContractTest<HapticRig>;

/// Ticks with `cmd` until `done()` or `seconds`; whether done() came true.
template <class Done>
bool run_until(HapticRig& r, const HapticCommand& cmd, double seconds, Done done) {
  for (double t = 0; t < seconds; t += 0.001) {
    r.run(0.001, cmd);
    if (done()) return true;
  }
  return done();
}

TEST_P(HapticContract, ReadsWhereTheHandleIsAndWhichButtonsArePressed) {
  ASSERT_TRUE(rig().bring_up());
  const kin::Vec3 at(0.01, -0.02, 0.13);  // [m] device frame, inside the workspace
  // GIVEN the operator holds the handle there pressing button 2
  if (rig().hold_handle(at, 0x4) == HalStatus::not_supported) GTEST_SKIP() << "nobody holds the handle of this backend";
  // WHEN the tick reads THEN it reads that position and those buttons, homed
  EXPECT_TRUE(run_until(rig(), {}, 1.0, [&] { return (rig().sample().measured_cp - at).norm() < 1e-4; }))
      << rig().sample().measured_cp.transpose();
  EXPECT_TRUE(run_until(rig(), {}, 0.2, [&] { return rig().sample().buttons == 0x4; }));
  EXPECT_TRUE(rig().sample().homed);
}

TEST_P(HapticContract, RendersTheWrittenForceAndNoneAfterDeactivate) {
  ASSERT_TRUE(rig().bring_up());
  kin::Vec3 f;
  if (rig().rendered_force(f) == HalStatus::not_supported) GTEST_SKIP() << "this backend cannot measure the rendered force";
  // WHEN a force is written THEN the device renders it
  const HapticCommand push{kin::Vec3(1.0, 0.5, -2.0)};
  EXPECT_TRUE(run_until(rig(), push, 1.0, [&] { return rig().rendered_force(f), (f - push.servo_cf).norm() < 0.02; }))
      << f.transpose();
  // WHEN the device is deactivated THEN no force remains (outputs safe)
  ASSERT_EQ(rig().dev().deactivate(), HalStatus::ok) << rig().dev().last_error();
  rig().rendered_force(f);
  EXPECT_LT(f.norm(), 0.02) << "force left on after deactivate: " << f.transpose();
}

INSTANTIATE_TEST_SUITE_P(Backends, HapticContract, ::testing::ValuesIn(haptic_backends()), backend_name<HapticRig>);

}  // namespace
}  // namespace pcnl::hal::contract
