#include "src/reg/reg_config.hpp"

#include "src/config/toml_table.hpp"

namespace pcnl::reg {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

double in(TomlTable& t, std::string_view key, double lo, double hi, const char* unit, double scale) {
  return t.number_in(key, {lo, hi, unit}) * scale;
}

CalibrationLimits read(const config::TomlDocument& doc) {
  TomlTable root = TomlTable::root(doc);
  TomlTable t = root.table("calibration");
  CalibrationLimits c;
  const double deg = kin::deg_to_rad(1.0);
  c.min_poses = static_cast<int>(t.integer_in("min_poses", {4, kMaxPivotPoses, "poses"}));
  c.min_spread = in(t, "min_spread_deg", 10, 120, "deg", deg);
  c.min_conditioning = in(t, "min_conditioning", 0.05, 0.9, "", 1.0);
  c.max_residual_rms = in(t, "max_residual_rms_mm", 0.02, 2, "mm", kMm);
  c.max_residual = in(t, "max_residual_mm", 0.05, 5, "mm", kMm);
  if (c.max_residual < c.max_residual_rms) {
    t.fail("max_residual_mm", "expected at least max_residual_rms_mm (" + config::format_number(c.max_residual_rms / kMm) +
                                  "), found " + config::format_number(c.max_residual / kMm));
  }
  c.max_tip_sigma = in(t, "max_tip_sigma_mm", 0.01, 2, "mm", kMm);
  c.outlier_factor = in(t, "outlier_factor", 2, 10, "", 1.0);
  c.outlier_min = in(t, "outlier_min_mm", 0.05, 5, "mm", kMm);
  c.design_tolerance = in(t, "design_tolerance_mm", 0.5, 50, "mm", kMm);
  c.design_line_tolerance = in(t, "design_line_tolerance_mm", 0.05, 5, "mm", kMm);
  c.design_axis_tolerance = in(t, "design_axis_tolerance_deg", 0.1, 10, "deg", deg);
  c.min_axis_baseline = in(t, "min_axis_baseline_mm", 10, 100, "mm", kMm);
  c.axis_baseline_tolerance = in(t, "axis_baseline_tolerance_mm", 0.05, 5, "mm", kMm);
  c.max_axis_sigma = in(t, "max_axis_sigma_deg", 0.05, 2, "deg", deg);
  c.max_age_days = in(t, "max_age_days", 1, 365, "days", 1.0);
  t.finish();
  return c;
}

}  // namespace

CalibrationLimits load_calibration_limits(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
CalibrationLimits parse_calibration_limits(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::reg
