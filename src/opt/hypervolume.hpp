// The hypervolume indicator: the volume dominated by a set of points (minimisation) and
// bounded by a reference point. Exact, by slicing along the last objective (HSO): fine for the
// few hundred points of a front in 2–4 objectives. Points not strictly better than the
// reference in every objective contribute nothing.
#pragma once

#include <vector>

namespace pcnl::opt {

double hypervolume(std::vector<std::vector<double>> points, const std::vector<double>& reference);

}  // namespace pcnl::opt
