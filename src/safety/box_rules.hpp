// The safety rules that tie the box's config to the safety limits, each in one place: the
// bending compensation's pivot offset stays inside the RCM interlock, a host without real-time
// guarantees may widen the tick budget and the device deadlines (never narrow them, never
// switch a check off). Pure functions; the composition root (fsm/system.hpp) applies them and
// reports what they changed.
#pragma once

#include "src/safety/safety_config.hpp"

namespace pcnl::safety {

/// The compensation's largest pivot offset [m]: the configured one, at most half the RCM
/// interlock's deviation limit, so that compensating never trips the RCM check.
double pivot_offset_limit(double configured, const SafetyLimits& s) noexcept;

/// A box config's tick budget [s] replaces safety.toml's when > 0 (a host without real-time
/// guarantees). Returns whether it did.
bool apply_tick_budget(SafetyLimits& s, double budget) noexcept;

/// A simulated box on a shared host: every device deadline (the heartbeat interlocks' ages) is
/// at least `tolerance` [s], so that a stall of the whole host is not a device fault; 0 keeps
/// the real deadlines. Returns whether it applied (tolerance > 0).
bool apply_stall_tolerance(SafetyLimits& s, double tolerance) noexcept;

}  // namespace pcnl::safety
