// The interlock checks: pure functions of one tick's snapshot (sensor values, their stamps,
// setpoints), the limits of config/safety.toml and the mask of interlocks the current state
// arms. No I/O, clock, heap or exceptions; the worst case is bounded (16 checks, at most
// 2 × kMaxRegions GJK queries of bounded iterations, and with an anatomy, 2 × kMaxAnatomy
// bounded MPR queries and 2 × (K + kMaxImagedClasses) ψ lookups: src/safety/anatomy.hpp). The
// latch that keeps trips until an operator reset lives here too, so that its rule ("refused
// while the cause persists") is as testable as the checks.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "src/kinematics/types.hpp"
#include "src/safety/anatomy.hpp"
#include "src/safety/interlock.hpp"
#include "src/safety/safety_config.hpp"

namespace pcnl::safety {

/// Everything the checks look at, gathered by the tick after read(). Stamps are monotonic [ns];
/// a stamp of 0 means "never received".
struct Snapshot {
  std::int64_t now_ns = 0;

  // CAN safety node (decoded TPDO1)
  std::int64_t node_stamp_ns = 0;
  bool estop_ok = false;
  bool power_expected = false;  ///< the host has asked for robot power
  bool power_feedback = false;
  bool pedal_enable = false;
  bool pedal_panic = false;
  bool node_fault_latched = false;

  // Falcon
  std::int64_t haptic_stamp_ns = 0;
  kin::Vec3 device_position = kin::Vec3::Zero();  ///< [m] device frame

  // Meca500
  std::int64_t arm_stamp_ns = 0;
  kin::Joints q_measured = kin::Joints::Zero();   ///< [rad]
  kin::Joints qd_measured = kin::Joints::Zero();  ///< [rad/s]
  bool has_command = false;                       ///< a servo setpoint was sent last tick
  kin::Joints q_commanded = kin::Joints::Zero();  ///< [rad] that setpoint

  // This tick's candidate motion (checked before it is sent)
  bool has_target = false;
  kin::Joints q_target = kin::Joints::Zero();  ///< [rad]
  kin::Vec3 tip_target = kin::Vec3::Zero();    ///< [m] base frame
  bool ik_failed = false;                      ///< the IK gave no usable solution

  kin::Vec3 tip_measured = kin::Vec3::Zero();  ///< [m] base frame, FK of q_measured
  bool has_entry = false;                      ///< a skin entry point is registered
  kin::Vec3 entry_point = kin::Vec3::Zero();  ///< [m] base frame, where the shaft enters the body
  bool withdrawing = false;  ///< the autonomous withdrawal moves the tool (anatomy: withdraw_margin)
  double rcm_deviation = 0.0;                    ///< [m] shaft line to entry point
  kin::Vec3 guidance_force = kin::Vec3::Zero();  ///< [N] device frame, requested (pre-clamp)

  double last_tick_duration = 0.0;  ///< [s]
};

/// What a tripped check measured, for the record and the console.
struct TripInfo {
  double value = 0.0;  ///< SI, in the check's own unit (s, rad, rad/s, m, N)
  double limit = 0.0;
  int index = -1;  ///< joint (0..5), region, or axis (0..2) when it applies
};

struct Evaluation {
  InterlockMask tripped = 0;
  std::array<TripInfo, kInterlockCount> info{};

  bool trips(Interlock i) const { return (tripped & bit(i)) != 0; }
};

/// Runs every check of `armed`; a check not armed never trips. With `anatomy`, the
/// forbidden_region check also guards its zones whenever a tip (measured or target) is under
/// the skin: the shaft from the entry point (the tip alone without one) to that tip; a trip's
/// index is then kAnatomyIndexBase + the zone, its value the tip's clearance [m], its limit the
/// zone's margin; for the imaged anatomy (ψ) imaged_trip_index(verdict, class), its value the
/// guaranteed clearance beyond the margins where the trace stopped [m], its limit the required
/// one (the tool's radius; less m_min while withdrawing). ψ is traced once for both tips when
/// they are within kFusedTipGap (src/safety/anatomy.hpp), after the convex findings.
Evaluation evaluate(const Snapshot& s, const SafetyLimits& lim, const kin::JointLimits& joints, InterlockMask armed,
                    const Anatomy* anatomy = nullptr) noexcept;

/// The most severe reaction of the interlocks in `m` (Reaction::none for an empty mask).
Reaction worst_reaction(InterlockMask m, const SafetyLimits& lim) noexcept;

/// "joint_speed: joint 3 at 52.1 deg/s, limit 45 deg/s" into `out` (always terminated).
void describe(Interlock i, const TripInfo& t, char* out, std::size_t size) noexcept;

/// Keeps every trip until reset; remembers what each one measured when it tripped.
class InterlockLatch {
 public:
  /// Latches the trips of `e`; returns the ones that were not latched before.
  InterlockMask update(const Evaluation& e, std::int64_t now_ns) noexcept;
  /// Clears the latch if no latched interlock trips in `current`; otherwise changes nothing
  /// and returns the latched interlocks that still trip.
  InterlockMask try_reset(const Evaluation& current) noexcept;

  InterlockMask latched() const { return latched_; }
  const TripInfo& info(Interlock i) const { return info_[static_cast<int>(i)]; }
  std::int64_t tripped_at(Interlock i) const { return when_[static_cast<int>(i)]; }
  std::uint32_t trip_count() const { return trips_; }  ///< trips recorded since start

 private:
  InterlockMask latched_ = 0;
  std::array<TripInfo, kInterlockCount> info_{};
  std::array<std::int64_t, kInterlockCount> when_{};
  std::uint32_t trips_ = 0;
};

}  // namespace pcnl::safety
