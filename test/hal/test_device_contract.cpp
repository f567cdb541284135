// The lifecycle contract of hal/device.hpp, run against every backend of every interface
// (contract_rigs.cpp lists them): the allowed transitions and the refusal of the others,
// activate ⇄ deactivate, a failed configure into `error` and out by cleanup, the read and write
// statuses through the lifecycle, a lost link as a device error the lifecycle recovers from, a
// silent far side as `disconnected` after its timeout (on the backend's clock: manual where it
// can be), and a tick that never allocates.
#include <gtest/gtest.h>

#include "test/hal/contract_rigs.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal::contract {
namespace {

using DeviceContract = ContractTest<Rig>;

bool is_sample(ReadStatus s) { return s == ReadStatus::ok || s == ReadStatus::no_new_sample; }

TEST_P(DeviceContract, CallsOutOfOrderAreRefusedAsInvalidStateAndChangeNothing) {
  Device& d = rig().device();
  // GIVEN an unconfigured device WHEN it is activated, deactivated or cleaned up THEN refused
  EXPECT_EQ(d.activate(), HalStatus::invalid_state);
  EXPECT_EQ(d.deactivate(), HalStatus::invalid_state);
  EXPECT_EQ(d.cleanup(), HalStatus::invalid_state);
  EXPECT_EQ(d.lifecycle(), Lifecycle::unconfigured);
  // GIVEN inactive: configure again and deactivate are refused
  ASSERT_EQ(d.configure(), HalStatus::ok) << d.last_error();
  EXPECT_EQ(d.lifecycle(), Lifecycle::inactive);
  EXPECT_EQ(d.configure(), HalStatus::invalid_state);
  EXPECT_EQ(d.deactivate(), HalStatus::invalid_state);
  EXPECT_EQ(d.lifecycle(), Lifecycle::inactive);
  // GIVEN active: configure, activate and cleanup are refused
  rig().before_activate();
  ASSERT_EQ(d.activate(), HalStatus::ok) << d.last_error();
  EXPECT_EQ(d.lifecycle(), Lifecycle::active);
  EXPECT_EQ(d.configure(), HalStatus::invalid_state);
  EXPECT_EQ(d.activate(), HalStatus::invalid_state);
  EXPECT_EQ(d.cleanup(), HalStatus::invalid_state) << "cleanup only from inactive or error";
  EXPECT_EQ(d.lifecycle(), Lifecycle::active);
  EXPECT_TRUE(is_sample(rig().ticks(0.02))) << "the refused calls disturbed the device: " << d.last_error();
}

TEST_P(DeviceContract, ActivateAndDeactivateAlternateAndCleanupReleasesTheDevice) {
  Device& d = rig().device();
  ASSERT_EQ(d.configure(), HalStatus::ok) << d.last_error();
  for (int round = 0; round < 2; ++round) {
    rig().before_activate();
    ASSERT_EQ(d.activate(), HalStatus::ok) << "round " << round << ": " << d.last_error();
    EXPECT_TRUE(is_sample(rig().ticks(0.05))) << "round " << round << ": " << d.last_error();
    ASSERT_EQ(d.deactivate(), HalStatus::ok) << "round " << round << ": " << d.last_error();
    EXPECT_EQ(d.lifecycle(), Lifecycle::inactive);
  }
  EXPECT_EQ(d.cleanup(), HalStatus::ok);
  EXPECT_EQ(d.lifecycle(), Lifecycle::unconfigured);
  EXPECT_EQ(rig().read_any(), ReadStatus::disconnected) << "read after cleanup";
}

TEST_P(DeviceContract, ReadAndWriteStatusesFollowTheLifecycle) {
  // GIVEN unconfigured THEN read is disconnected and write sends nothing
  EXPECT_EQ(rig().read_any(), ReadStatus::disconnected);
  const WriteStatus w0 = rig().write_neutral();
  EXPECT_TRUE(w0 == WriteStatus::dropped || w0 == WriteStatus::disconnected) << to_string(w0);
  // GIVEN active THEN writes are ok, reads deliver samples: ok ones newer than the last,
  // no_new_sample ones the same sample again
  ASSERT_TRUE(rig().bring_up());
  rig().ticks(0.02);
  std::int64_t last = rig().stamp();
  int fresh = 0;
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(rig().write_neutral(), WriteStatus::ok) << "tick " << k;
    rig().pass(0.001);
    const ReadStatus r = rig().read_any();
    ASSERT_TRUE(is_sample(r)) << "tick " << k << ": " << to_string(r) << " " << rig().device().last_error();
    if (r == ReadStatus::ok) {
      EXPECT_GT(rig().stamp(), last) << "tick " << k << ": ok without a newer sample";
      ++fresh;
    } else {
      EXPECT_EQ(rig().stamp(), last) << "tick " << k << ": no_new_sample changed the sample's stamp";
    }
    last = rig().stamp();
  }
  EXPECT_GT(fresh, 5) << "hardly any new sample in 100 ms";
}

TEST_P(DeviceContract, AFailedConfigureIsAnErrorThatOnlyCleanupLeaves) {
  Device& d = rig().device();
  CONTRACT_INJECT(rig(), Fault::configure_fails);
  // WHEN configure fails THEN failed, in error, with a reason
  EXPECT_EQ(d.configure(), HalStatus::failed);
  EXPECT_EQ(d.lifecycle(), Lifecycle::error);
  EXPECT_STRNE(d.last_error(), "");
  // THEN from error only cleanup is allowed
  EXPECT_EQ(d.activate(), HalStatus::invalid_state);
  EXPECT_EQ(d.deactivate(), HalStatus::invalid_state);
  EXPECT_EQ(d.configure(), HalStatus::invalid_state);
  EXPECT_EQ(d.lifecycle(), Lifecycle::error);
  EXPECT_EQ(d.cleanup(), HalStatus::ok);
  EXPECT_EQ(d.lifecycle(), Lifecycle::unconfigured);
  // AND once the cause is gone the device comes up
  rig().heal();
  EXPECT_TRUE(rig().bring_up());
}

TEST_P(DeviceContract, ALostLinkIsADeviceErrorAndTheLifecycleReconnects) {
  Device& d = rig().device();
  ASSERT_TRUE(rig().bring_up());
  rig().ticks(0.02);
  CONTRACT_INJECT(rig(), Fault::link_lost);
  // WHEN the link breaks THEN reads say so within the link's timeout, the device is in error,
  // and writes no longer succeed
  const ReadStatus r = rig().ticks(rig().silence_timeout() + 0.02);
  EXPECT_TRUE(r == ReadStatus::disconnected || r == ReadStatus::error) << to_string(r);
  EXPECT_EQ(d.lifecycle(), Lifecycle::error) << "a backend that detects a fault moves itself to error (hal/device.hpp)";
  EXPECT_NE(rig().write_neutral(), WriteStatus::ok);
  EXPECT_STRNE(d.last_error(), "");
  // THEN cleanup, configure and activate bring it back once the link is there again
  rig().heal();
  if (d.lifecycle() == Lifecycle::active) {
    ASSERT_EQ(d.deactivate(), HalStatus::ok);
  }
  ASSERT_EQ(d.cleanup(), HalStatus::ok);
  ASSERT_TRUE(rig().bring_up());
  EXPECT_TRUE(is_sample(rig().ticks(0.05))) << d.last_error();
}

TEST_P(DeviceContract, ASilentFarSideIsDisconnectedAfterItsTimeoutAndNotBefore) {
  ASSERT_TRUE(rig().bring_up());
  rig().ticks(0.02);
  CONTRACT_INJECT(rig(), Fault::silent);
  const double timeout = rig().silence_timeout();
  ASSERT_GT(timeout, 0.0) << "a backend that can be silent must say after how long that is a disconnect";
  // WHEN the far side stops sending THEN for half the timeout reads still deliver samples (on a
  // manual clock; on the wall clock a stalled host may legitimately run past the timeout)
  for (double t = 0; rig().manual_clock() && t < 0.5 * timeout; t += 0.001) {
    ASSERT_NE(rig().ticks(0.001), ReadStatus::disconnected) << "disconnected after " << t * 1e3 << " ms of silence";
  }
  // AND past the timeout (with a margin for the last message; on the wall clock, with a second
  // for a loaded host) they say disconnected
  const double limit = rig().manual_clock() ? 0.6 * timeout + 0.03 : timeout + 1.0;
  ReadStatus r = ReadStatus::ok;
  for (double t = 0; t < limit && r != ReadStatus::disconnected; t += 0.001) r = rig().ticks(0.001);
  EXPECT_EQ(r, ReadStatus::disconnected) << "still " << to_string(r) << " after the timeout";
  EXPECT_STRNE(rig().device().last_error(), "");
  rig().heal();
}

TEST_P(DeviceContract, TheTicksReadAndWriteNeverAllocate) {
  ASSERT_TRUE(rig().bring_up());
  rig().ticks(0.05);  // warm up: buffers reach their working size
  std::uint64_t allocs = 0;
  for (int k = 0; k < 200; ++k) {
    {
      pcnl::testing::ThreadAllocationScope scope;  // the tick's thread, and only its two calls
      rig().read_any();
      rig().write_neutral();
      allocs += scope.count();
    }
    rig().pass(0.001);
  }
  EXPECT_EQ(allocs, 0u);
}

INSTANTIATE_TEST_SUITE_P(Backends, DeviceContract, ::testing::ValuesIn(all_backends()), backend_name<Rig>);

}  // namespace
}  // namespace pcnl::hal::contract
