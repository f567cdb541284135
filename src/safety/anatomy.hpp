// The patient's anatomy as run-time forbidden zones: the scenario's obstacle structures, each
// grown by its margin (beyond the tool's radius), which the tool inside the body must never
// reach: neither the tip nor the shaft segment from the skin entry to the tip. Checked in the
// tick by the forbidden_region interlock (src/safety/interlocks.hpp), so that it trips while
// the clearance is still ≤ margin and > 0, never after the tool has entered a structure.
//
// Everything the tick needs is precomputed at load into fixed arrays (a bounding sphere per
// structure for the cull); a check is a segment-to-point distance per structure, a box's face
// slabs (walls and floors, whose bounding spheres hold the workspace), and for the few that
// can matter the tip's closed-form distance (sphere, box, capsule, cylinder) or one bounded MPR
// query (safety::intersect) of the shaft as a capsule of the tool's radius against the
// structure grown by its margin: no heap, no exceptions, at most kMaxAnatomy × 2 ×
// max_iterations support calls. Built from a scenario by
// src/plan/anatomy_regions.hpp (this layer knows no scenario).
#pragma once

#include <array>

#include "src/kinematics/types.hpp"
#include "src/safety/forbidden_region.hpp"

namespace pcnl::safety {

inline constexpr int kMaxAnatomy = 32;
/// A forbidden_region trip's TripInfo::index at or above this is anatomy structure index − it.
inline constexpr int kAnatomyIndexBase = 1000;

struct AnatomyZone {
  ConvexRegion region;  ///< base frame [m], ungrown
  double margin = 0.0;  ///< [m] below this clearance (beyond the tool's radius) it trips
  /// [m] the same while withdrawing (MotionMode::retract): 0 from a scenario, so that only
  /// contact of the tool's surface with the structure trips. The withdrawal retraces the route
  /// the tool came in on (fsm/phase_controllers.cpp; test_anatomy_guard pins its clearance to
  /// the insertion's) and is the way out of every fault with the tool inside: a trip within the
  /// margin there would persist in Fault and leave the tool in the patient.
  double withdraw_margin = 0.0;
  kin::Vec3 bound_center = kin::Vec3::Zero();  ///< [m] sphere enclosing the region (the cull)
  double bound_radius = 0.0;                   ///< [m]
};

struct Anatomy {
  std::array<AnatomyZone, kMaxAnatomy> zones{};
  int count = 0;
  double tool_radius = 0.0;                    ///< [m]
  kin::Vec3 skin_point = kin::Vec3::Zero();    ///< [m] a point of the skin plane
  kin::Vec3 skin_normal = kin::Vec3::UnitZ();  ///< unit, outward: the body is below the plane
  int max_iterations = 32;                     ///< per MPR loop
  /// Guard the straight shaft from the entry to the tip too. Right for a rigid tool on a
  /// straight track; a needle steered along a curved route leaves that chord in every phase
  /// after it (its body follows the tip's own track, which the tip check covered tick by tick;
  /// teleoperation in the kidney moves the tip a few mm about the route's end), so there the
  /// chord would trip where the tool is not: on the phantom's route it passes inside the rod's
  /// margin, and guarding it in teleoperation faulted the normal procedure.
  bool guard_shaft = true;
};

/// A sphere enclosing `r` (its centre and radius [m]), for the cull.
void bounding_sphere(const ConvexRegion& r, kin::Vec3& center, double& radius) noexcept;

/// Whether `tip` [m, base frame] is under the skin plane (the tool is inside the body).
bool under_skin(const Anatomy& a, const kin::Vec3& tip) noexcept;

struct AnatomyHit {
  int zone = -1;  ///< the first zone reached, -1: none
  RegionHit hit = RegionHit::outside;
  double tip_clearance = 0.0;  ///< [m] the tip's surface to that zone's structure (for the record)
  double margin = 0.0;         ///< [m] the zone's margin that applied
};

/// The first zone whose structure, grown by its margin, meets the shaft from `entry` to `tip`
/// (a capsule of the tool's radius; entry = tip checks the tip alone). Undecided counts as met.
/// Bounded, no allocation.
AnatomyHit check_anatomy(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing = false) noexcept;

}  // namespace pcnl::safety
