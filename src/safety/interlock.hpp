// The names of the safety interlocks and of the reactions they trip, as DESIGN.md's safety
// concept lists them. Interlocks are numbered so that a set of them is one 32-bit mask and the
// tick never compares strings; names exist for config keys, logs and the console.
#pragma once

#include <cstdint>
#include <string_view>

namespace pcnl::safety {

enum class Interlock : std::uint8_t {
  estop_chain,         ///< ESTOP_OK dropped (or power feedback lost while power is expected)
  enable_pedal,        ///< dead-man pedal released or pressed through (panic) during motion
  safety_node_fault,   ///< the CAN node reports a latched fault
  heartbeat_haptic,    ///< Falcon sample older than its limit
  heartbeat_arm,       ///< Meca500 sample older than its limit
  heartbeat_can_node,  ///< no valid TPDO1 within its limit
  joint_divergence,    ///< commanded and measured joints differ too much
  joint_limit_margin,  ///< a joint (measured or commanded) closer to its limit than allowed
  joint_speed,         ///< a measured joint speed above its limit
  rcm_deviation,       ///< the shaft line passes too far from the entry point
  forbidden_region,    ///< tip inside a forbidden region, or the tool within an anatomy zone
  workspace_box,       ///< the tool tip (measured or target) outside the workspace box
  force_clamp,         ///< the requested guidance force exceeds its clamp
  ik_failure,          ///< the constrained IK gave no usable solution this tick
  tick_overrun,        ///< the previous tick took longer than its budget
  non_finite,          ///< NaN or inf in any input
};
inline constexpr int kInterlockCount = 16;

using InterlockMask = std::uint32_t;
constexpr InterlockMask bit(Interlock i) { return InterlockMask{1} << static_cast<int>(i); }
inline constexpr InterlockMask kAllInterlocks = (InterlockMask{1} << kInterlockCount) - 1;

/// Stop categories of IEC 60204-1, in increasing severity.
enum class Reaction : std::uint8_t {
  none,
  safe_hold,        ///< category 2: stop motion, keep power, hold position
  controlled_stop,  ///< category 1: decelerate, then remove power
  estop,            ///< category 0: remove power at once
};

constexpr bool more_severe(Reaction a, Reaction b) { return static_cast<int>(a) > static_cast<int>(b); }

/// The config / log name of an interlock ("joint_speed").
std::string_view name(Interlock i) noexcept;
std::string_view name(Reaction r) noexcept;
/// The reverse lookup for the config loader; false when `s` names no reaction.
bool reaction_from_name(std::string_view s, Reaction& out) noexcept;

}  // namespace pcnl::safety
