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
//
// The imaged anatomy (specs/imaging-anatomy.md §4.6), when set: the safety field ψ (every
// obstacle class's distance less its margin, folded into one field) queried in the base frame,
// checked after the convex zones by sphere tracing (src/anatomy/shaft_trace.hpp) from the tip
// back to the entry (the tip alone without the shaft): at most K ≤ 64 lookups, every verdict
// but `clear` trips. While withdrawing only contact trips, as for the convex zones: the trace
// then requires r − m_min instead of r, m_min the smallest margin folded into ψ, since
// c_lo(ψ) ≥ r − m_min gives dist(x, U_c) ≥ r + m_c − m_min ≥ r for every class c (no contact),
// and along the insertion's own track, where c_lo(ψ) ≥ r held up to the trip, it holds with
// m_min to spare. (The largest margin would over-relax: a class of small margin could be
// touched.) With an obstacle of margin 0 the withdrawal is checked as the insertion was.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>

#include "src/anatomy/sdf.hpp"
#include "src/anatomy/sdf_lookup.hpp"
#include "src/anatomy/shaft_trace.hpp"
#include "src/kinematics/types.hpp"
#include "src/safety/forbidden_region.hpp"

namespace pcnl::safety {

inline constexpr int kMaxAnatomy = 32;
/// A forbidden_region trip's TripInfo::index at or above this is anatomy structure index − it.
inline constexpr int kAnatomyIndexBase = 1000;
/// AnatomyHit::zone of the imaged anatomy (ψ), after the convex zones' 0 … kMaxAnatomy − 1.
inline constexpr int kImagedZone = kMaxAnatomy;
/// A forbidden_region trip's TripInfo::index at or above this is the imaged anatomy's:
/// kImagedIndexBase + 16 · verdict (anatomy::ShaftVerdict) + the tissue class (anatomy::TissueClass)
/// of the obstacle field nearest (less its margin) where the trace stopped, kUnknownClass when
/// none could be told (outside the grid, no per-class field).
inline constexpr int kImagedIndexBase = 2000;
inline constexpr int kUnknownClass = 15;
/// Per-class obstacle fields the imaged guard keeps lookups of, to name the class at a trip.
inline constexpr int kMaxImagedClasses = 8;

constexpr int imaged_trip_index(anatomy::ShaftVerdict v, int tissue_class) {
  return kImagedIndexBase + 16 * static_cast<int>(v) + (tissue_class >= 0 && tissue_class < 16 ? tissue_class : kUnknownClass);
}
constexpr bool is_imaged_trip(int index) { return index >= kImagedIndexBase && index < kImagedIndexBase + 16 * anatomy::kShaftVerdicts; }
constexpr anatomy::ShaftVerdict imaged_trip_verdict(int index) {
  return static_cast<anatomy::ShaftVerdict>((index - kImagedIndexBase) / 16);
}
constexpr int imaged_trip_class(int index) { return (index - kImagedIndexBase) % 16; }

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

/// An obstacle class's own field (no margin folded), looked up only to name a trip.
struct ImagedClass {
  std::optional<anatomy::SdfLookup> field;  ///< base frame [m] → mm
  std::uint8_t tissue_class = 0;            ///< anatomy::TissueClass
  double margin_mm = 0.0;                   ///< [mm] m_c, as folded into ψ
  int field_index = -1;                     ///< in ImagedAnatomy::sdf->fields
};

/// ψ in the base frame, and what the trace needs. Copies share the Sdf (the lookups point
/// into it), so a copied Anatomy stays valid.
struct ImagedAnatomy {
  std::shared_ptr<const anatomy::Sdf> sdf;
  std::optional<anatomy::SdfLookup> psi;  ///< queried in metres of the base frame
  int psi_index = -1;                     ///< in sdf->fields
  int max_lookups = anatomy::kMaxShaftLookups;  ///< K per check (tip and shaft together), ≤ 64
  double step_min_mm = 0.4;                     ///< [mm] δ_min = ½ h_min of ψ's grid
  double withdraw_relief_mm = 0.0;              ///< [mm] m_min: see the file comment
  std::array<ImagedClass, kMaxImagedClasses> classes{};
  int class_count = 0;

  bool set() const { return psi.has_value(); }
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
  ImagedAnatomy imaged;  ///< unset: only the convex zones
};

/// A sphere enclosing `r` (its centre and radius [m]), for the cull.
void bounding_sphere(const ConvexRegion& r, kin::Vec3& center, double& radius) noexcept;

/// Whether `tip` [m, base frame] is under the skin plane (the tool is inside the body).
bool under_skin(const Anatomy& a, const kin::Vec3& tip) noexcept;

struct AnatomyHit {
  int zone = -1;  ///< the first zone reached (kImagedZone: ψ), -1: none
  RegionHit hit = RegionHit::outside;
  /// [m] the tip's surface to that zone's structure (for the record); imaged: c_lo(ψ) where the
  /// trace stopped, the guaranteed clearance beyond the margins
  double tip_clearance = 0.0;
  /// [m] the zone's margin that applied; imaged: the required clearance r of the trace (the
  /// tool's radius, less m_min while withdrawing)
  double margin = 0.0;
  anatomy::ShaftTrace trace{};  ///< imaged: the trace (verdict, lookups, where it stopped)
  int tissue_class = kUnknownClass;  ///< imaged: the nearest obstacle class where it stopped
  int field = -1;                    ///< imaged: that class's field in Anatomy::imaged.sdf
  int trip_index() const { return zone == kImagedZone ? imaged_trip_index(trace.verdict, tissue_class) : kAnatomyIndexBase + zone; }
};

/// The first zone whose structure, grown by its margin, meets the shaft from `entry` to `tip`
/// (a capsule of the tool's radius; entry = tip checks the tip alone). Undecided counts as met.
/// Then, with the imaged anatomy set and no convex zone met, ψ along the same shaft (tip first):
/// any verdict but clear is a hit (zone kImagedZone; hit inside for violated and tight,
/// undecided for undecided and outside). Bounded, no allocation.
AnatomyHit check_anatomy(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing = false) noexcept;

/// The convex zones alone (check_anatomy without ψ).
AnatomyHit check_convex(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing = false) noexcept;

/// ψ alone along the shaft from `entry` to `tip` (traced from the tip), as check_anatomy does it,
/// with the required clearance widened by `widen` [m] (see kFusedTipGap); zone −1 when clear or
/// when the imaged anatomy is not set.
AnatomyHit check_imaged(const Anatomy& a, const kin::Vec3& entry, const kin::Vec3& tip, bool withdrawing = false,
                        double widen = 0.0) noexcept;

/// [m] Up to this distance between the measured and the target tip, one ψ trace decides both
/// shafts of a tick (they share the entry): the target's, with r widened by that distance —
/// every point of the measured shaft lies within it of the target shaft's point at the same
/// fraction, and the clearance less margin is 1-Lipschitz. It trips at most this much early;
/// farther apart (a tracking fault) each shaft is traced alone.
inline constexpr double kFusedTipGap = 0.2e-3;

}  // namespace pcnl::safety
