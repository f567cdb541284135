#include "src/safety/interlock.hpp"

#include <array>

namespace pcnl::safety {

namespace {
constexpr std::array<std::string_view, kInterlockCount> kNames = {
    "estop_chain",      "enable_pedal",       "safety_node_fault", "heartbeat_haptic", "heartbeat_arm",    "heartbeat_can_node",
    "joint_divergence", "joint_limit_margin", "joint_speed",       "rcm_deviation",    "forbidden_region", "workspace_box",
    "force_clamp",      "ik_failure",         "tick_overrun",      "non_finite",
};
constexpr std::array<std::string_view, 4> kReactions = {"none", "safe_hold", "controlled_stop", "estop"};
}  // namespace

std::string_view name(Interlock i) noexcept {
  const auto k = static_cast<std::size_t>(i);
  return k < kNames.size() ? kNames[k] : "?";
}

std::string_view name(Reaction r) noexcept {
  const auto k = static_cast<std::size_t>(r);
  return k < kReactions.size() ? kReactions[k] : "?";
}

bool reaction_from_name(std::string_view s, Reaction& out) noexcept {
  for (std::size_t k = 1; k < kReactions.size(); ++k) {  // "none" is not a reaction to configure
    if (kReactions[k] == s) {
      out = static_cast<Reaction>(k);
      return true;
    }
  }
  return false;
}

}  // namespace pcnl::safety
