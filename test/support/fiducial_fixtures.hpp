// The registration tests' fiducial layouts, poses and touches: src/reg/fiducial_sim.hpp (shared
// with pcnl-register montecarlo), visible as pcnl::testing::….
#pragma once

#include "src/reg/fiducial_sim.hpp"

namespace pcnl::testing {
using namespace reg::sim;  // NOLINT(google-build-using-namespace): the fixtures' own names
}  // namespace pcnl::testing
