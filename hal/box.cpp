#include "hal/box.hpp"

#include <cstdio>

#include "hal/can/can_safety_node.hpp"
#include "hal/can/socketcan_bus.hpp"
#include "hal/falcon/falcon_device.hpp"
#include "hal/falcon/libftdi_link.hpp"
#include "hal/meca500/meca500_arm.hpp"
#include "hal/meca500/tcp_transport.hpp"
#include "hal/rt/realtime.hpp"
#include "hal/sim/sim_world.hpp"
#include "hal/sim/virtual_time.hpp"

namespace pcnl::hal {

namespace {

// Virtual time (every device simulated in-process: config loading checks it) or real time.
void time_base(const config::BoxConfig& cfg, Box& b) {
  if (cfg.loop.virtual_time) {
    auto clock = std::make_unique<sim::VirtualClock>();
    b.pacer = std::make_unique<sim::VirtualPacer>(*clock, cfg.loop.period);
    b.clock = std::move(clock);
    b.tick_clock = std::make_unique<ThreadCpuClock>();
  } else {
    b.clock = std::make_unique<SteadyClock>();
    b.pacer = std::make_unique<Pacer>(cfg.loop.period);
    b.tick_clock = std::make_unique<SteadyClock>();
  }
}

}  // namespace

// ------------------------------------------------------------------------------- factory

Box make_box(const config::BoxConfig& cfg) {
  Box b;
  sim::SimWorld* sim = nullptr;
  time_base(cfg, b);
  if (cfg.any_simulated()) {
    auto w = std::make_unique<sim::SimWorld>(cfg, *b.clock, dynamic_cast<sim::VirtualClock*>(b.clock.get()));
    sim = w.get();
    b.world = std::move(w);
  } else {
    b.world = std::make_unique<NullWorld>();
  }

  if (cfg.haptic.backend == config::HapticBackend::sim) {
    b.haptic = sim->make_haptic();
    b.backends.push_back("haptic: simulated Falcon (byte-level) with a simulated " + cfg.op.skill + " operator");
  } else {
    falcon::FalconOptions o;
    o.firmware_path = cfg.haptic.firmware;
    b.haptic = std::make_unique<falcon::FalconDevice>(std::make_shared<falcon::LibFtdiLink>(cfg.haptic.index), o);
    b.backends.push_back("haptic: Novint Falcon #" + std::to_string(cfg.haptic.index) + " over libftdi1");
  }
  if (cfg.arm.backend == config::ArmBackend::sim) {
    b.arm = sim->make_arm();
    b.backends.push_back("arm: simulated Meca500 (in-process robot model)");
  } else {
    b.arm = std::make_unique<meca500::Meca500Arm>(std::make_unique<meca500::TcpTransport>(cfg.arm.host, cfg.arm.port));
    b.backends.push_back("arm: Meca500 over TCP " + cfg.arm.host + ":" + std::to_string(cfg.arm.port));
  }
  if (cfg.node.backend == config::NodeBackend::sim) {
    b.node = sim->make_node();
    b.backends.push_back("safety node: simulated CAN node over a socketpair");
  } else {
    const pcnl::can::NodeIds ids{static_cast<std::uint8_t>(cfg.node.node_id), static_cast<std::uint8_t>(cfg.node.host_id)};
    auto bus = std::make_unique<can::SocketCanBus>(cfg.node.interface);
    bus->set_filter({ids.node_heartbeat(), ids.tpdo1(), ids.emcy()});
    b.node = std::make_unique<can::CanSafetyNode>(std::move(bus), *b.clock, ids);
    char id[8];
    std::snprintf(id, sizeof id, "0x%02X", cfg.node.node_id);
    b.backends.push_back("safety node: SocketCAN " + cfg.node.interface + ", node " + id);
  }
  return b;
}

}  // namespace pcnl::hal
