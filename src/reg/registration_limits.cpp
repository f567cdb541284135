#include "src/reg/registration_limits.hpp"

#include "src/config/toml_table.hpp"

namespace pcnl::reg {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

RegistrationLimits read(const config::TomlDocument& doc) {
  TomlTable root = TomlTable::root(doc);
  // The tool calibration's table shares the file; its own loader checks it.
  if (root.has("calibration")) root.table("calibration");
  if (root.has("setup")) root.table("setup");  // src/reg/setup_config.cpp's
  TomlTable t = root.table("registration");
  RegistrationLimits l;
  l.min_fiducials = static_cast<int>(t.integer_in("min_fiducials", {4, 16, "fiducials"}));
  l.fle_assumed = t.number_in("fle_assumed_mm", {0.05, 3, "mm"}) * kMm;
  l.max_fre_rms = t.number_in("max_fre_rms_mm", {0.1, 5, "mm"}) * kMm;
  l.max_fre_point = t.number_in("max_fre_point_mm", {0.1, 5, "mm"}) * kMm;
  if (l.max_fre_point < l.max_fre_rms) {
    t.fail("max_fre_point_mm", "expected at least max_fre_rms_mm (" + config::format_number(l.max_fre_rms / kMm) + "), found " +
                                   config::format_number(l.max_fre_point / kMm));
  }
  l.max_predicted_tre = t.number_in("max_predicted_tre_mm", {0.1, 5, "mm"}) * kMm;
  l.max_check_error = t.number_in("max_check_error_mm", {0.1, 5, "mm"}) * kMm;
  l.loo_factor = t.number_in("loo_factor", {2, 10, ""});
  l.loo_min = t.number_in("loo_min_mm", {0.1, 5, "mm"}) * kMm;
  l.max_age = t.number_in("max_age_min", {1, 1440, "min"}) * 60.0;
  t.finish();
  root.finish();
  return l;
}

}  // namespace

RegistrationLimits load_registration_limits(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
RegistrationLimits parse_registration_limits(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::reg
