// The console's `sim ACTION` command (src/control/command.hpp) carried out on the world: a
// simulated box's pedal, e-stop, clutch and fault injection (hal::World::act), so an operator
// can practise recovery from pcnl-step as from a script. The action text goes to the world as
// typed: the world alone knows its actions (hal::kWorldActions), so a new one needs no change
// here. A box with real devices (hal::NullWorld) refuses every one.
#pragma once

#include <cstddef>

#include "hal/world.hpp"

namespace pcnl::hal {

/// Between ticks, on the loop's thread: acts and writes the reply line into out (NUL-ended):
/// "ok sim ACTION", or "error: sim ACTION: …" naming why (real devices; an unknown action, with
/// the actions the world knows). True when the world acted. Never allocates.
bool simulate(World& world, const char* action, char* out, std::size_t size) noexcept;

}  // namespace pcnl::hal
