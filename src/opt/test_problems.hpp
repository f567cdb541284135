// The standard multi-objective test problems (Zitzler, Deb, Thiele 2000; Deb et al. 2002):
// ZDT1, ZDT2, ZDT3, ZDT4, ZDT6 and DTLZ2 (3 objectives), with their usual sizes, and the
// hypervolume of each problem's true front for the usual reference points.
#pragma once

#include <string>

#include "src/opt/nsga2.hpp"

namespace pcnl::opt {

/// "zdt1" … "zdt6", "dtlz2"; throws std::invalid_argument for anything else.
Problem test_problem(const std::string& name);
/// The reference point used for its hypervolume: (1, 1) for ZDT, (1, 1, 1) for DTLZ2 — except
/// ZDT3, whose front reaches f2 < 0 (its usual reference is also (1, 1)).
std::vector<double> reference_point(const std::string& name);

}  // namespace pcnl::opt
