// The safety node's contract (hal/safety_node.hpp), run against every node backend
// (contract_rigs.cpp): the e-stop chain and the enabling pedal are read as the operator sets
// them, and — where the node itself is in reach — the host's writes are its heartbeat: written
// each tick they keep the node's enable output on with the request, stopped they make the node
// latch a fault and drop it. The lifecycle, statuses and the node heartbeat's timeout are the
// device suite's (test_device_contract.cpp).
#include <gtest/gtest.h>

#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

using SafetyNodeContract = ContractTest<SafetyNodeRig>;

TEST_P(SafetyNodeContract, ReadsTheEstopChainAndThePedalAsTheOperatorSetsThem) {
  ASSERT_TRUE(rig().bring_up());
  const SafetyNodeCommand request{true, false};
  ASSERT_EQ(rig().set_inputs(false, true), HalStatus::ok);
  rig().run(0.06, request);
  EXPECT_TRUE(rig().sample().operational);
  EXPECT_TRUE(rig().sample().estop_ok);
  EXPECT_TRUE(rig().sample().pedal_enable);
  // WHEN the e-stop is pressed THEN it is read within 10 ms (one TPDO1 period)
  rig().set_inputs(true, true);
  rig().run(0.01, request);
  EXPECT_FALSE(rig().sample().estop_ok);
  // WHEN it is released and the pedal let go THEN both are read
  rig().set_inputs(false, false);
  rig().run(0.01, request);
  EXPECT_TRUE(rig().sample().estop_ok);
  EXPECT_FALSE(rig().sample().pedal_enable);
}

TEST_P(SafetyNodeContract, TheHostsWritesAreItsHeartbeatTheNodeWatches) {
  ASSERT_TRUE(rig().bring_up());
  bool enabled = false, latched = false;
  if (rig().node_enable_output(enabled) == HalStatus::not_supported) GTEST_SKIP() << "the node itself is not in reach";
  // GIVEN the host writes its enable request every tick THEN the node energises its output
  rig().run(0.06, SafetyNodeCommand{true, false});
  rig().node_enable_output(enabled);
  EXPECT_TRUE(enabled);
  // WHEN the host stops writing for longer than the node's watch (60 ms) THEN the node latches a
  // fault and drops the output
  for (int k = 0; k < 80; ++k) {
    rig().pass(0.001);
    rig().read_any();
  }
  rig().node_enable_output(enabled);
  ASSERT_EQ(rig().node_fault_latched(latched), HalStatus::ok);
  EXPECT_TRUE(latched) << "no host heartbeat for 80 ms";
  EXPECT_FALSE(enabled);
}

INSTANTIATE_TEST_SUITE_P(Backends, SafetyNodeContract, ::testing::ValuesIn(safety_node_backends()), backend_name<SafetyNodeRig>);

}  // namespace
}  // namespace pcnl::hal::contract
