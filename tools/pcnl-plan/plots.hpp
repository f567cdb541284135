// pcnl-plan's plots of a plan: anatomy.png (the structures in three orthographic views with
// every candidate and the chosen path) and front.png (the front as pairwise objective scatter
// plots), through the one plotting helper (tools/common/plot.hpp).
#pragma once

#include <array>
#include <string>

#include "src/plan/planner.hpp"

namespace pcnl::plan_tool {

/// Writes the plots of `r` under `dir`; marks: the knee, safest and shortest candidates.
/// Returns 0 when drawn, 2 when python3/matplotlib is missing or the script failed (said).
int write_plan_plots(const plan::Scenario& s, const plan::PlanResult& r, int chosen, const std::array<int, 3>& marks,
                     const std::string& dir);

}  // namespace pcnl::plan_tool
