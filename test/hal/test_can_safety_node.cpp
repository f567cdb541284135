// The CAN safety node backend against the simulated node over a socketpair carrying
// `struct can_frame` bytes (this machine, like most CI runners, has no PF_CAN), on a manual
// clock so that every timeout boundary is exact: the spec's minimum test list (§9.2). A last
// case runs on a real CAN interface when there is one, and otherwise says why it skips.
#include <sys/socket.h>
#include <unistd.h>

#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "hal/can/can_safety_node.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "src/can/sim_node.hpp"
#include "test/support/alloc_counter.hpp"

namespace pcnl::hal::can {
namespace {

using pcnl::can::Frame;
using pcnl::can::SimNode;
constexpr std::int64_t kMs = 1'000'000;

class NodeRig : public ::testing::Test {
 protected:
  void SetUp() override {
    int fds[2];
    ASSERT_EQ(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, fds), 0);
    auto host = std::make_unique<SocketCanBus>(SocketCanBus::adopt(fds[0]));
    host->set_filter({0x710, 0x190, 0x090});
    node_bus_ = std::make_unique<SocketCanBus>(SocketCanBus::adopt(fds[1]));
    node_fd_ = fds[1];
    backend_ = std::make_unique<CanSafetyNode>(std::move(host), clock_);
  }
  /// One 1 ms tick: the node's side, then the host's read and write.
  ReadStatus tick(bool host_writes = true) {
    clock_.advance(kMs);
    if (node_bus_) {
      Frame f;
      while (node_bus_->read(f) == 1) sim_.on_frame(f, clock_.now_ns(), out_);
      sim_.step(clock_.now_ns(), out_);
      for (const Frame& o : out_) node_bus_->write(o);
    }
    out_.clear();
    const ReadStatus st = backend_->read(sample_);
    if (host_writes) backend_->write(cmd_);
    return st;
  }
  ReadStatus ticks(int n, bool host_writes = true) {
    ReadStatus st = ReadStatus::ok;
    for (int k = 0; k < n; ++k) st = tick(host_writes);
    return st;
  }
  void bring_up() {
    if (backend_->lifecycle() == Lifecycle::unconfigured) {
      ASSERT_EQ(backend_->configure(), HalStatus::ok) << backend_->last_error();
    }
    sim_.power_on(clock_.now_ns(), out_);
    ticks(30);
    ASSERT_EQ(backend_->activate(), HalStatus::ok) << backend_->last_error();
    cmd_.enable_request = true;
    ticks(60);
    ASSERT_TRUE(sample_.operational) << "node not operational after NMT start";
  }
  ManualClock clock_;
  SimNode sim_;
  std::vector<Frame> out_;
  std::unique_ptr<SocketCanBus> node_bus_;
  int node_fd_ = -1;
  std::unique_ptr<CanSafetyNode> backend_;
  SafetyNodeSample sample_;
  SafetyNodeCommand cmd_;
};

TEST_F(NodeRig, BringsTheNodeUpAndReadsItsInputs) {
  ASSERT_EQ(backend_->configure(), HalStatus::ok);
  EXPECT_EQ(tick(), ReadStatus::no_new_sample) << "no heartbeat yet, but within 1 s";
  bring_up();
  EXPECT_TRUE(sample_.estop_ok);
  EXPECT_TRUE(sample_.pedal_enable);
  EXPECT_TRUE(sample_.power_feedback) << "enable output energised: host heartbeat, RPDO1, request, chain";
  EXPECT_TRUE(sim_.enable_output());
  EXPECT_GT(sample_.stamp_ns, 0);
  EXPECT_EQ(backend_->counters().crc_errors, 0u);
}

TEST_F(NodeRig, ANodeThatNeverAppearsIsDisconnectedAfterOneSecond) {
  ASSERT_EQ(backend_->configure(), HalStatus::ok);
  EXPECT_EQ(ticks(999), ReadStatus::no_new_sample);
  EXPECT_EQ(ticks(2), ReadStatus::disconnected);
  EXPECT_NE(std::string(backend_->last_error()).find("within 1 s"), std::string::npos);
}

TEST_F(NodeRig, HeartbeatTimeoutBoundaryNoFaultAt59msFaultAt61ms) {
  bring_up();
  sim_.faults.no_heartbeat = true;
  // The last heartbeat came at most 20 ms ago; find it, then count from it.
  const std::int64_t last = sample_.heartbeat_stamp_ns;
  while (clock_.now_ns() - last < 59 * kMs) EXPECT_NE(tick(), ReadStatus::disconnected) << (clock_.now_ns() - last) / kMs;
  EXPECT_NE(tick(), ReadStatus::disconnected);  // 60 ms: not yet (more than 60 is the fault)
  tick();
  EXPECT_EQ(tick(), ReadStatus::disconnected) << "62 ms without a heartbeat";
}

TEST_F(NodeRig, TheNodeWatchesTheHostHeartbeatAndFaultAckClearsOnceItIsBack) {
  bring_up();
  ticks(61, false);  // the host stops writing: its heartbeat and RPDO1 stop
  ticks(5, false);
  EXPECT_TRUE(sim_.fault_latched());
  EXPECT_FALSE(sim_.enable_output());
  ticks(20);
  EXPECT_TRUE(sample_.fault_latched) << "reported in TPDO1 byte 5";
  EXPECT_FALSE(sample_.power_feedback);
  EXPECT_GE(backend_->counters().emcy, 1u);
  EXPECT_EQ(backend_->counters().last_emcy_code, 0x8130) << "heartbeat error";
  cmd_.fault_ack = true;  // one tick's pulse is enough: the backend holds it for one RPDO1
  tick();
  cmd_.fault_ack = false;
  ticks(40);
  EXPECT_FALSE(sim_.fault_latched());
  EXPECT_FALSE(sample_.fault_latched);
  EXPECT_TRUE(sim_.enable_output());
}

TEST_F(NodeRig, Tpdo1FaultsAreCountedAndNeverRefreshTheStamp) {
  bring_up();
  struct Case {
    const char* name;
    bool pcnl::can::NodeFaults::*fault;
    std::uint32_t NodeCounters::*counter;
  };
  const Case cases[] = {{"bad CRC", &pcnl::can::NodeFaults::bad_crc, &NodeCounters::crc_errors},
                        {"wrong DLC", &pcnl::can::NodeFaults::wrong_dlc, &NodeCounters::wrong_dlc},
                        {"stale counter", &pcnl::can::NodeFaults::freeze_counter, &NodeCounters::stale},
                        {"wrong COB-ID", &pcnl::can::NodeFaults::wrong_id, nullptr}};
  for (const Case& c : cases) {
    ticks(20);
    sim_.faults.*c.fault = true;
    ticks(12);  // a frozen counter still sends one new value
    const std::int64_t stamp = sample_.stamp_ns;
    ticks(50);
    EXPECT_EQ(sample_.stamp_ns, stamp) << c.name << ": a bad TPDO1 refreshed the stamp";
    if (c.counter) {
      EXPECT_GT(backend_->counters().*c.counter, 0u) << c.name;
    }
    sim_.faults.*c.fault = false;
    ticks(20);
    EXPECT_GT(sample_.stamp_ns, stamp) << c.name << ": good frames did not come back";
  }
  sim_.faults.counter_jump = 5;
  ticks(20);
  EXPECT_GE(backend_->counters().lost, 5u) << "a jump of 6 is 5 frames lost; accepted";
}

TEST_F(NodeRig, InconsistentBitsAreAHostFault) {
  bring_up();
  pcnl::can::SafetyStatus lie;
  lie.estop_ch_a = true, lie.estop_ok = true, lie.counter = 200;  // ESTOP_OK with channel B open
  node_bus_->write(pcnl::can::encode_tpdo1({}, lie));
  EXPECT_EQ(tick(), ReadStatus::error);
  EXPECT_TRUE(sample_.fault_latched);
  EXPECT_GE(backend_->counters().inconsistent, 1u);
}

TEST_F(NodeRig, EstopPressAndPedalReleaseArriveWithinACycle) {
  bring_up();
  sim_.inputs.estop_a = sim_.inputs.estop_b = false;
  int k = 0;
  for (; k < 10 && sample_.estop_ok; ++k) tick();
  EXPECT_FALSE(sample_.estop_ok);
  EXPECT_LE(k, 3) << "the change goes out as an event TPDO1, not at the next 10 ms";
  sim_.inputs.estop_a = sim_.inputs.estop_b = true;
  sim_.inputs.pedal_a = sim_.inputs.pedal_b = false;
  ticks(5);
  EXPECT_FALSE(sample_.pedal_enable);
  sim_.inputs.pedal_panic = true;
  sim_.inputs.pedal_a = sim_.inputs.pedal_b = true;
  ticks(5);
  EXPECT_TRUE(sample_.pedal_panic);
  EXPECT_FALSE(sample_.pedal_enable) << "pressed through";
  sim_.inputs.pedal_panic = false;
  ticks(5);
  EXPECT_TRUE(sample_.pedal_enable);
}

TEST_F(NodeRig, ANodeRebootMidRunIsAnErrorAndTheLifecycleRestartsIt) {
  bring_up();
  sim_.reboot(clock_.now_ns(), out_);
  EXPECT_EQ(tick(), ReadStatus::error);
  EXPECT_NE(std::string(backend_->last_error()).find("restarted"), std::string::npos);
  ASSERT_EQ(backend_->deactivate(), HalStatus::ok);
  ASSERT_EQ(backend_->activate(), HalStatus::ok);  // NMT start again
  const std::int64_t before = sample_.stamp_ns;
  ticks(40);
  EXPECT_TRUE(sample_.operational);
  EXPECT_GT(sample_.stamp_ns, before) << "TPDO1 flows again";
  EXPECT_NE(tick(), ReadStatus::error);
}

TEST_F(NodeRig, ABusThatGoesAwayIsDisconnected) {
  bring_up();
  node_bus_.reset();  // the other end closes
  EXPECT_EQ(tick(), ReadStatus::disconnected);
  EXPECT_EQ(backend_->lifecycle(), Lifecycle::error);
}

TEST_F(NodeRig, BusOffIsDisconnectedUntilTheControllerRestarts) {
  bring_up();
  sim_.faults.bus_off = true;
  ticks(2);
  EXPECT_EQ(tick(), ReadStatus::disconnected);
  EXPECT_NE(std::string(backend_->last_error()).find("bus-off"), std::string::npos);
  EXPECT_GE(backend_->counters().error_frames, 1u);
  sim_.faults.bus_restarted = true;
  ticks(30);
  EXPECT_NE(tick(), ReadStatus::disconnected) << "back after the restart";
}

TEST_F(NodeRig, ReadAndWriteNeverAllocate) {
  bring_up();
  std::size_t allocs = 0;
  for (int k = 0; k < 2000; ++k) {
    clock_.advance(kMs);
    Frame f;
    while (node_bus_->read(f) == 1) sim_.on_frame(f, clock_.now_ns(), out_);
    sim_.step(clock_.now_ns(), out_);
    for (const Frame& o : out_) node_bus_->write(o);
    out_.clear();
    pcnl::testing::AllocationScope scope;  // only the backend's tick calls are counted
    backend_->read(sample_);
    backend_->write(cmd_);
    allocs += scope.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_TRUE(sample_.operational);
}

TEST_F(NodeRig, AFullTxQueueDropsAndCountsButNeverBlocks) {
  bring_up();
  // Nobody reads the node's end: the socketpair fills up.
  for (int k = 0; k < 20000; ++k) {
    clock_.advance(kMs);
    backend_->write(cmd_);
  }
  EXPECT_GT(backend_->counters().tx_dropped, 0u);
}

TEST(CanOnARealInterface, BringsTheNodeUpOnVcan0) {
  std::string why;
  if (!SocketCanBus::kernel_supports_can(why))
    GTEST_SKIP() << "no kernel CAN support here (" << why << "); runs where PF_CAN and vcan0 exist";
  SocketCanBus probe("vcan0");
  if (!probe.open(why))
    GTEST_SKIP() << "no vcan0 interface (" << why << "); create it with: ip link add dev vcan0 type vcan && ip link set up vcan0";
  probe.close();
  ManualClock clock;
  auto host = std::make_unique<SocketCanBus>("vcan0");
  host->set_filter({0x710, 0x190, 0x090});
  SocketCanBus node_side("vcan0");
  ASSERT_TRUE(node_side.open(why)) << why;
  CanSafetyNode backend(std::move(host), clock);
  ASSERT_EQ(backend.configure(), HalStatus::ok) << backend.last_error();
  SimNode sim;
  std::vector<Frame> out;
  sim.power_on(clock.now_ns(), out);
  SafetyNodeSample s;
  SafetyNodeCommand cmd{true, false};
  auto run = [&](int n) {
    for (int k = 0; k < n; ++k) {
      clock.advance(kMs);
      Frame f;
      while (node_side.read(f) == 1) sim.on_frame(f, clock.now_ns(), out);
      sim.step(clock.now_ns(), out);
      for (const Frame& o : out) node_side.write(o);
      out.clear();
      usleep(200);  // let the kernel deliver
      backend.read(s);
      backend.write(cmd);
    }
  };
  run(30);
  ASSERT_EQ(backend.activate(), HalStatus::ok);
  run(60);
  EXPECT_TRUE(s.operational);
  EXPECT_TRUE(s.estop_ok);
}

}  // namespace
}  // namespace pcnl::hal::can
