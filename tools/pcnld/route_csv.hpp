// pcnld --route-out: the prepared access route as CSV, one row per point — the planned tip,
// the IK's two-point target, the shaft's tilt from the entry axis and the predicted deflection.
#pragma once

#include <string>

#include "src/plan/access.hpp"

namespace pcnl::pcnld {

/// Throws std::runtime_error naming the file when it cannot be written.
void write_route_csv(const plan::AccessRoute& route, const std::string& file);

}  // namespace pcnl::pcnld
