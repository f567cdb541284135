// `pcnl-register check reg.toml`: the chain check pcnld runs before the procedure may start
// (specs/registration.md §5.4, src/reg/chain.*) on files: the calibration, the registration, the
// scenario and the path belong together (hashes) and are fresh (ages), the registration is
// verified; then the predicted TRE (eq. 46 with the registration's fit fiducials and FLE) along
// the path's B-spline against max_predicted_tre_mm. Exit 0 "chain ok" with the hashes; 1 naming
// what does not match (both values) or where the TRE exceeds the limit; 2 on bad input (a file
// that does not load, including one whose own hash does not match its content).
#pragma once

#include <string>

#include "tools/common/cli.hpp"

namespace pcnl::register_tool {

int check_cmd(const std::string& registration_file, const cli::Args& a);

}  // namespace pcnl::register_tool
