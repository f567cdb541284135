// `pcnl-register montecarlo`: the Fitzpatrick check of specs/registration.md §6 as a tool.
// Seeded simulated registrations (a uniformly random true pose per trial, isotropic touch noise
// of 3-D RMS FLE — the generator of the unit tests, src/reg/fiducial_sim.hpp) compare
// the expected TRE of eq. 46 with the observed RMS TRE at the target (0, 0, −80) mm and at two
// off-centre points, the RMS FRE with √(1 − 2/N)·FLE (eq. 10), and report Pearson ρ(FRE, TRE at
// the target), which theory puts near zero. Layouts: §3.4's check-value layout (N = 6) and a
// spread layout of N = 4, 6, 8 (box corners around the target's side, the first four a
// tetrahedron), or with --fiducials N the spread layout of N alone.
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 when every ratio agrees within 20 % and every |ρ| is below its bound, 1 if not,
/// 2 bad usage.
int montecarlo_cmd(const cli::Args& a);

}  // namespace pcnl::register_tool
