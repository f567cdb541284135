// The CAN safety-node driver (hal/can/can_safety_node on the real SocketCAN backend) as contract
// backends, with the simulated node (src/can/sim_node) on the far side of the bus and a manual
// clock for every timeout: over a socketpair carrying `struct can_frame` bytes (this machine,
// like most CI runners, has no PF_CAN), and over a real vcan0 interface where the kernel has one.
#include <sys/socket.h>
#include <unistd.h>

#include <vector>

#include "hal/can/can_safety_node.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "src/can/sim_node.hpp"
#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

using can::SocketCanBus;
constexpr std::int64_t kMs = 1'000'000;
const std::vector<std::uint32_t> kHostFilter = {0x710, 0x190, 0x090};

/// The host's bus: the real SocketCanBus, made afresh at every open (so that the lifecycle can
/// reconnect after the far end went away), with the node's end handed to the rig.
class RigBus final : public can::CanBus {
 public:
  RigBus(std::unique_ptr<SocketCanBus>& node_end, bool vcan) : node_end_(node_end), vcan_(vcan) {}
  bool fail_next_open = false;

  bool open(std::string& why) override {
    if (fail_next_open) return fail_next_open = false, why = "simulated: the CAN interface is missing", false;
    if (vcan_) {
      host_ = std::make_unique<SocketCanBus>("vcan0");
      node_end_ = std::make_unique<SocketCanBus>("vcan0");
      if (!node_end_->open(why)) return false;
    } else {
      int fds[2];
      if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, fds) != 0) return why = "socketpair failed", false;
      host_ = std::make_unique<SocketCanBus>(SocketCanBus::adopt(fds[0]));
      node_end_ = std::make_unique<SocketCanBus>(SocketCanBus::adopt(fds[1]));
    }
    host_->set_filter(kHostFilter);
    return host_->open(why);
  }
  void close() noexcept override {
    if (host_) host_->close();
  }
  int read(pcnl::can::Frame& out) noexcept override { return host_ ? host_->read(out) : -1; }
  int write(const pcnl::can::Frame& f) noexcept override { return host_ ? host_->write(f) : -1; }

 private:
  std::unique_ptr<SocketCanBus> host_;
  std::unique_ptr<SocketCanBus>& node_end_;
  bool vcan_;
};

class SimNodeRig final : public SafetyNodeRig {
 public:
  explicit SimNodeRig(bool vcan) : vcan_(vcan) {
    auto bus = std::make_unique<RigBus>(node_end_, vcan);
    bus_ = bus.get();
    dev_ = std::make_unique<can::CanSafetyNode>(std::move(bus), clock_);
  }
  std::string missing() override {
    if (!vcan_) return "";
    std::string why;
    if (!SocketCanBus::kernel_supports_can(why)) return "no kernel CAN support (" + why + "); runs where PF_CAN and vcan0 exist";
    SocketCanBus probe("vcan0");
    if (!probe.open(why)) return "no vcan0 interface (" + why + "); ip link add dev vcan0 type vcan && ip link set up vcan0";
    return "";
  }
  can::CanSafetyNode& dev() override { return *dev_; }
  /// Each millisecond: the node reads what the host sent, steps, and answers.
  void pass(double seconds) override {
    for (double t = 0; t < seconds; t += 0.001) {
      clock_.advance(kMs);
      if (!node_end_) continue;
      pcnl::can::Frame f;
      while (node_end_->read(f) == 1) sim_.on_frame(f, clock_.now_ns(), out_);
      sim_.step(clock_.now_ns(), out_);
      for (const pcnl::can::Frame& o : out_) node_end_->write(o);
      out_.clear();
      if (vcan_) usleep(200);  // let the kernel deliver
    }
  }
  /// The node powers up (once) and the host hears its boot-up and heartbeats.
  void before_activate() override {
    if (!powered_) sim_.power_on(clock_.now_ns(), out_), powered_ = true;
    ticks(0.030);
  }
  HalStatus inject(Fault f) override {
    if (f == Fault::configure_fails) bus_->fail_next_open = true;
    else if (f == Fault::link_lost) node_end_.reset();  // the other end closes
    else sim_.faults.no_heartbeat = true;               // the node keeps listening, says nothing
    return HalStatus::ok;
  }
  void heal() override { sim_.faults = {}; }
  double silence_timeout() const override { return 0.060; }  // NodeTimeouts::heartbeat_ns
  HalStatus set_inputs(bool estop_pressed, bool pedal_enable) override {
    sim_.inputs.estop_a = sim_.inputs.estop_b = !estop_pressed;
    sim_.inputs.pedal_a = sim_.inputs.pedal_b = pedal_enable;
    return HalStatus::ok;
  }
  HalStatus node_enable_output(bool& out) override { return out = sim_.enable_output(), HalStatus::ok; }
  HalStatus node_fault_latched(bool& out) override { return out = sim_.fault_latched(), HalStatus::ok; }

 private:
  bool vcan_;
  ManualClock clock_;
  pcnl::can::SimNode sim_;
  std::vector<pcnl::can::Frame> out_;
  std::unique_ptr<SocketCanBus> node_end_;
  RigBus* bus_ = nullptr;
  std::unique_ptr<can::CanSafetyNode> dev_;
  bool powered_ = false;
};

}  // namespace

std::vector<Backend<SafetyNodeRig>> can_backends() {
  return {{"sim_node_socketpair", [] { return std::make_unique<SimNodeRig>(false); }},
          {"socketcan_vcan0", [] { return std::make_unique<SimNodeRig>(true); }}};
}

}  // namespace pcnl::hal::contract
