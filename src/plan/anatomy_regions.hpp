// The scenario → run-time anatomy wiring: a scenario's obstacle structures, with their margins
// and the tool's radius, as the forbidden zones the tick checks (src/safety/anatomy.hpp).
// Structures marked `obstacle = false` (the kidney the path enters) are left out, as the
// planner leaves them out: the route must reach its target through them. The targets
// themselves are points that load_scenario has already checked clear of every obstacle by its
// margin, so a planned route never ends inside a zone. Imaged structures (the label table's)
// have no convex region: they are guarded through ψ, attached by the registered overload.
#pragma once

#include "src/kinematics/types.hpp"
#include "src/plan/scenario.hpp"
#include "src/safety/anatomy.hpp"

namespace pcnl::plan {

/// Each zone is the structure grown by its full margin: the guard trips as the tool's surface
/// comes within the margin, before it is crossed. The planner's paths keep clearance ≥ margin
/// (path_problem's sparse check with half a sample gap to spare), and the simulated arm tracks
/// them to well under the slack the shipped plans leave (phantom: 0.92 mm), so a nominal run
/// does not trip; a real arm's larger tracking error trips it, which is the safe side. While
/// withdrawing only contact trips (safety::AnatomyZone::withdraw_margin): the withdrawal
/// retraces the route it came in on and is the way out of every fault with the tool inside.
/// Throws config::ConfigError naming the scenario file when it has more obstacles than
/// safety::kMaxAnatomy. `max_iterations` bounds each MPR loop (safety.toml's forbidden_query).
/// The imaged anatomy is not attached: its fields are in the image frame.
safety::Anatomy anatomy_regions(const Scenario& s, int max_iterations);

/// The same for `registered`, the scenario already moved into the base frame (its convex
/// structures, skin and tool), and, when it has imaging (sdf and safety_field set), ψ queried
/// in the base frame through T_base←image = (R, t) [SI] with K = `max_lookups` (≤ 64): the
/// Anatomy shares the Sdf. The margin relief while withdrawing is the smallest margin of the
/// imaged obstacle structures (and at most ψ's folded margin); the per-class obstacle fields
/// (their structures' `field`, up to safety::kMaxImagedClasses) are kept to name a trip.
/// Throws as above, and anatomy::SdfError for an R that is not a rotation or a bad field index.
safety::Anatomy anatomy_regions(const Scenario& registered, int max_iterations, const kin::Mat3& base_from_image_rotation,
                                const kin::Vec3& base_from_image_translation, int max_lookups = anatomy::kMaxShaftLookups);

}  // namespace pcnl::plan
