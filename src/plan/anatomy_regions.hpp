// The scenario → run-time anatomy wiring: a scenario's obstacle structures, with their margins
// and the tool's radius, as the forbidden zones the tick checks (src/safety/anatomy.hpp).
// Structures marked `obstacle = false` (the kidney the path enters) are left out, as the
// planner leaves them out: the route must reach its target through them. The targets
// themselves are points that load_scenario has already checked clear of every obstacle by its
// margin, so a planned route never ends inside a zone.
#pragma once

#include "src/plan/scenario.hpp"
#include "src/safety/anatomy.hpp"

namespace pcnl::plan {

/// How far [m] the tool may follow its plan inside a structure's margin before the run-time
/// guard trips: the planner puts paths on the margin's edge (clearance ≥ margin, no slack), and
/// the arm tracks the plan to within a millimetre (test_controller pins < 1 mm), so a guard at
/// the margin itself would trip on tracking error. Each zone is the structure grown by
/// max(margin − allowance, margin / 2): it still trips with the clearance > 0, never after
/// the tool has entered the structure. While withdrawing, only contact trips
/// (safety::AnatomyZone::withdraw_margin).
inline constexpr double kTrackingAllowance = 1e-3;

/// Throws config::ConfigError naming the scenario file when it has more obstacles than
/// safety::kMaxAnatomy. `max_iterations` bounds each MPR loop (safety.toml's forbidden_query).
safety::Anatomy anatomy_regions(const Scenario& s, int max_iterations, double allowance = kTrackingAllowance);

}  // namespace pcnl::plan
