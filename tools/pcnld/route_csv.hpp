// pcnld --route-out: the prepared access route as CSV, one row per point — the planned tip,
// the IK's two-point target, the shaft's tilt from the entry axis and the predicted deflection,
// in SI with the unit in each column's name (s_m, tip_x_m, ik_tip_x_m, shaft_x_m, tilt_rad,
// deflection_m; inside is 0 or 1). pcnl-log report --route reads it.
#pragma once

#include <string>

#include "src/plan/access.hpp"

namespace pcnl::pcnld {

/// Throws std::runtime_error naming the file when it cannot be written.
void write_route_csv(const plan::AccessRoute& route, const std::string& file);

}  // namespace pcnl::pcnld
