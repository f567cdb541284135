// The thresholds and reactions of the interlocks, from config/safety.toml. Loaded once before
// the loop; the tick reads this struct by const reference. Every limit is SI here (the file's
// keys carry their units: _ms, _deg, _mm, _n, _us).
#pragma once

#include <array>
#include <string>

#include "src/kinematics/types.hpp"
#include "src/safety/forbidden_region.hpp"
#include "src/safety/interlock.hpp"

namespace pcnl::safety {

inline constexpr int kMaxRegions = 16;

struct SafetyLimits {
  std::string file;                                  ///< where it came from, for messages
  std::array<Reaction, kInterlockCount> reaction{};  ///< per interlock, never `none`

  double haptic_max_age = 0.0;    ///< [s] newest Falcon sample may be this old
  double arm_max_age = 0.0;       ///< [s] newest Meca500 sample
  double can_node_max_age = 0.0;  ///< [s] last valid TPDO1 (spec: 3 × 10 ms)

  double joint_divergence = 0.0;                      ///< [rad] |q_cmd − q_meas| per joint
  double joint_limit_margin = 0.0;                    ///< [rad] to the active limit set
  kin::Joints joint_speed_max = kin::Joints::Zero();  ///< [rad/s] per joint

  double rcm_max_deviation = 0.0;  ///< [m] shaft line to entry point

  kin::Vec3 workspace_min = kin::Vec3::Zero();  ///< [m] base frame
  kin::Vec3 workspace_max = kin::Vec3::Zero();  ///< [m] base frame

  std::array<ConvexRegion, kMaxRegions> regions{};  ///< base frame
  int region_count = 0;
  RegionQuery region_query{};

  double guidance_force_max = 0.0;  ///< [N] device frame, norm of the requested force
  double tick_budget = 0.0;         ///< [s] longest acceptable tick
};

/// Reads `path`; throws config::ConfigError naming file, key, line and what was expected.
SafetyLimits load_safety_limits(const std::string& path);
SafetyLimits parse_safety_limits(const std::string& text, const std::string& name);

}  // namespace pcnl::safety
