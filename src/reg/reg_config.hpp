// The [calibration] table of config/registration.toml: the acceptance of a tool calibration
// (specs/registration.md §2.2–§2.3), every number inside its physical range
// (docs/config-ranges.md), converted to SI. Other tables of the file ([registration]) belong to
// their own loaders and are not read here.
#pragma once

#include <string>

#include "src/reg/pivot.hpp"

namespace pcnl::reg {

/// Throws config::ConfigError (file:line:col: calibration.key: expected …, found …).
CalibrationLimits load_calibration_limits(const std::string& path);
CalibrationLimits parse_calibration_limits(const std::string& text, const std::string& name);

}  // namespace pcnl::reg
