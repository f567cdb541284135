// `pcnl-register pivot`: the offline tool calibration (specs/registration.md §2.1, §2.3) from
// recorded still poses — flange poses as the Meca500 reports them (--poses, mobile XYZ Euler,
// in Mecademic's flange reference frame FRF unless --pose-frame flange) or joint records
// (--joints, FK by the robot config's DH chain: the DH flange frame 6). Solved by
// reg::calibrate_pivot against the [calibration] limits of registration.toml and the design tool
// of meca500.toml (turned into the poses' frame); the tip is reported in the poses' frame and in
// both flange frames, R_flange←FRF derived from the Meca500's zero check pose and the configured
// chain. --out writes the calibration file (joint records only: the file keeps each pose's joints).
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 accepted (a warning allowed), 1 refused, 2 bad input (thrown as usage or input errors).
int pivot_cmd(const cli::Args& a);

}  // namespace pcnl::register_tool
