#include "hal/control/sim_command.hpp"

#include <cstdio>

namespace pcnl::hal {

bool simulate(World& world, const char* action, char* out, std::size_t size) noexcept {
  switch (world.act(action)) {
    case WorldStatus::ok: std::snprintf(out, size, "ok sim %s", action); return true;
    case WorldStatus::not_supported:
      std::snprintf(out, size, "error: sim %s: refused: this box has real devices; sim commands act only on a simulated box",
                    action);
      return false;
    case WorldStatus::unknown: break;
  }
  std::snprintf(out, size, "error: sim %s: unknown action; expected one of: %s", action, kWorldActions);
  return false;
}

}  // namespace pcnl::hal
