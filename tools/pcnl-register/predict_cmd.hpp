// `pcnl-register predict`: the registration's predicted TRE before anything is touched
// (specs/registration.md §3.4–§3.6, §7): eq. 46 of Fitzpatrick, West & Maurer (1998) at each
// target and entry of the scenario from its fit fiducials' image positions and an assumed FLE,
// with the configuration checks and the TRE guard of register_points (run on the noise-free
// touches the fiducials themselves are); --choose K picks K of the candidate (fit) fiducials that
// keep the worst predicted TRE over the targets low, greedily (the best three by exhaustive
// search, then one at a time the one that lowers the worst TRE most); --path adds the predicted
// TRE along a planned path; --plot draws the TRE maps through each target and along the path.
#pragma once

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

/// Exit status: 0 accepted (a warning allowed), 1 refused (configuration, or a predicted TRE
/// above max_predicted_tre_mm), 2 bad input (thrown).
int predict_cmd(const cli::Args& a);

}  // namespace pcnl::register_tool
