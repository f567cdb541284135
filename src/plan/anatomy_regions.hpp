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

/// Each zone is the structure grown by its full margin: the guard trips as the tool's surface
/// comes within the margin, before it is crossed. The planner's paths keep clearance ≥ margin
/// (path_problem's sparse check with half a sample gap to spare), and the simulated arm tracks
/// them to well under the slack the shipped plans leave (phantom: 0.92 mm), so a nominal run
/// does not trip; a real arm's larger tracking error trips it, which is the safe side. While
/// withdrawing only contact trips (safety::AnatomyZone::withdraw_margin): the withdrawal
/// retraces the route it came in on and is the way out of every fault with the tool inside.
/// Throws config::ConfigError naming the scenario file when it has more obstacles than
/// safety::kMaxAnatomy. `max_iterations` bounds each MPR loop (safety.toml's forbidden_query).
safety::Anatomy anatomy_regions(const Scenario& s, int max_iterations);

}  // namespace pcnl::plan
