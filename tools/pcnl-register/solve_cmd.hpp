// `pcnl-register solve`: pcnld's `register touch … solve … verify` offline (specs/registration.md
// §3, §5.4, §7) from recorded touches — touches.csv (fiducial,q1_deg,…,q6_deg: each touch's
// averaged still joints) — with the tool of a calibration file (the FK of the robot config's
// chain with that tool frame gives the robot points) and the scenario's fiducials. The same code
// pcnld runs: a reg::SetupSession with the calibration installed takes every fit touch, solves
// (register_points: configuration, distances, mirror, FRE, leave-one-out, predicted TRE at the
// scenario's targets) and verifies every check fiducial touched (verify_check); --out writes the
// registration file (src/reg/registration_file.*) carrying the scenario's and the calibration's
// hashes, verified when a check passed.
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 accepted (a warning allowed), 1 refused, 2 bad input (thrown).
int solve_cmd(const cli::Args& a);

}  // namespace pcnl::register_tool
