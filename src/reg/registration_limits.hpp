// The acceptance limits of the paired-point image-to-robot registration (specs/registration.md
// §3.6), in SI, and their loader from the `[registration]` table of config/registration.toml.
// The defaults are the spec's; the file must state every key (a missing or misspelt key is
// refused, so a typo never falls back to a default), each inside its physical range
// (docs/config-ranges.md). The `[calibration]` table of the same file belongs to the tool
// calibration's loader and is left to it.
#pragma once

#include <string>

namespace pcnl::reg {

struct RegistrationLimits {
  int min_fiducials = 4;              ///< fit fiducials touched (never below 4: 3 leave no redundancy)
  double fle_assumed = 0.5e-3;        ///< [m] √(image localisation² + touch²), floor of the FLE the predictions use
  double max_fre_rms = 1.0e-3;        ///< [m] goodness of fit: checks FLE, not TRE
  double max_fre_point = 1.5e-3;      ///< [m] any one fiducial's residual
  double max_predicted_tre = 2.0e-3;  ///< [m] eq. 46 at every target
  double max_check_error = 2.0e-3;    ///< [m] the verification touch (§3.7)
  double loo_factor = 3.0;            ///< leave-one-out flag: e_k > loo_factor·√⟨e_k²⟩ …
  double loo_min = 1.0e-3;            ///< [m] … and e_k > loo_min
  double max_age = 240.0 * 60.0;      ///< [s] older registrations need `register verify` again
};

/// Throws config::ConfigError (file:line:col: key: expected …, found …).
RegistrationLimits load_registration_limits(const std::string& path);
RegistrationLimits parse_registration_limits(const std::string& text, const std::string& name);

}  // namespace pcnl::reg
