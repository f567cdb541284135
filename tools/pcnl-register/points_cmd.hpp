// `pcnl-register points`: the offline paired-point registration image → robot
// (specs/registration.md §3) from two CSV files of named points — the fiducials in the image
// and where the calibrated tip touched them — matched by name. Solved by reg::register_points
// with the [registration] limits of registration.toml; reports R and t (robot = R·image + t, in
// the image file's own coordinates), the FRE per fiducial, leave-one-out, the estimated FLE and
// the predicted TRE (Fitzpatrick, West & Maurer 1998, eq. 46) at --target for the given FLE; plots
// the per-fiducial figures and the predicted TRE on two orthogonal planes through the target.
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 accepted (a warning allowed), 1 refused, 2 bad input (thrown).
int points_cmd(const cli::Args& a);

}  // namespace pcnl::register_tool
