// The one HAL factory: builds the box from its config — its three devices, each with its real
// backend (libftdi1 Falcon, Meca500 over TCP, SocketCAN node) or its simulated one, the world
// around them, and the box's time:
//
//   clock       the box clock the devices and the loop read: CLOCK_MONOTONIC, or virtual time
//   pacer       what the loop waits on before each tick: absolute deadlines on CLOCK_MONOTONIC,
//               or one period of virtual time without sleeping
//   tick_clock  what the controller measures its tick's duration on: CLOCK_MONOTONIC, or the
//               thread's CPU clock on virtual time (no deadline there; a busy host's
//               preemption says nothing about the tick)
//   world       the simulated world when any device is simulated (hal/sim/sim_world.hpp: the
//               robot model, the operator's hand, the CAN node, fault injection), else a null
//               world (hal/world.hpp)
//
// Backends are chosen here, once, before the loop; nothing above hal/ asks which it has.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hal/arm.hpp"
#include "hal/clock.hpp"
#include "hal/haptic_device.hpp"
#include "hal/pacer.hpp"
#include "hal/safety_node.hpp"
#include "hal/world.hpp"
#include "src/config/box_config.hpp"

namespace pcnl::hal {

struct Box {
  std::unique_ptr<Clock> clock;
  std::unique_ptr<Clock> tick_clock;
  std::unique_ptr<LoopPacer> pacer;
  std::unique_ptr<World> world;  ///< never null
  std::unique_ptr<HapticDevice> haptic;
  std::unique_ptr<Arm> arm;
  std::unique_ptr<SafetyNode> node;
  std::vector<std::string> backends;  ///< one line per device: "arm: Meca500 over TCP 127.0.0.1:10000"
};

/// Builds the devices (unconfigured) from `cfg`, which must outlive the box.
Box make_box(const config::BoxConfig& cfg);

}  // namespace pcnl::hal
