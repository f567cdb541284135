#include "src/safety/box_rules.hpp"

#include <algorithm>

namespace pcnl::safety {

double pivot_offset_limit(double configured, const SafetyLimits& s) noexcept {
  return std::min(configured, 0.5 * s.rcm_max_deviation);
}

bool apply_tick_budget(SafetyLimits& s, double budget) noexcept {
  if (!(budget > 0)) return false;
  s.tick_budget = budget;
  return true;
}

bool apply_stall_tolerance(SafetyLimits& s, double tolerance) noexcept {
  if (!(tolerance > 0)) return false;
  s.haptic_max_age = std::max(s.haptic_max_age, tolerance);
  s.arm_max_age = std::max(s.arm_max_age, tolerance);
  s.can_node_max_age = std::max(s.can_node_max_age, tolerance);
  return true;
}

}  // namespace pcnl::safety
