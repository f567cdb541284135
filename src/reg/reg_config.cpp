#include "src/reg/reg_config.hpp"

#include "src/config/toml_table.hpp"

namespace pcnl::reg {

namespace {

using config::TomlTable;
constexpr double kMm = 1e-3;

CalibrationLimits read(const config::TomlDocument& doc) {
  TomlTable root = TomlTable::root(doc);
  TomlTable t = root.table("calibration");
  CalibrationLimits c;
  const double deg = kin::deg_to_rad(1.0);
  c.min_poses = static_cast<int>(t.integer_in("min_poses", {4, kMaxPivotPoses, "poses"}));
  c.min_spread = t.number_in("min_spread_deg", {10, 120, "deg"}) * deg;
  c.min_conditioning = t.number_in("min_conditioning", {0.05, 0.9, ""});
  c.max_residual_rms = t.number_in("max_residual_rms_mm", {0.02, 2, "mm"}) * kMm;
  c.max_residual = t.number_in("max_residual_mm", {0.05, 5, "mm"}) * kMm;
  if (c.max_residual < c.max_residual_rms) {
    t.fail("max_residual_mm", "expected at least max_residual_rms_mm (" + config::format_number(c.max_residual_rms / kMm) +
                                  "), found " + config::format_number(c.max_residual / kMm));
  }
  c.max_tip_sigma = t.number_in("max_tip_sigma_mm", {0.01, 2, "mm"}) * kMm;
  c.outlier_factor = t.number_in("outlier_factor", {2, 10, ""});
  c.outlier_min = t.number_in("outlier_min_mm", {0.05, 5, "mm"}) * kMm;
  c.design_tolerance = t.number_in("design_tolerance_mm", {0.5, 50, "mm"}) * kMm;
  c.design_line_tolerance = t.number_in("design_line_tolerance_mm", {0.05, 5, "mm"}) * kMm;
  c.design_axis_tolerance = t.number_in("design_axis_tolerance_deg", {0.1, 10, "deg"}) * deg;
  c.min_axis_baseline = t.number_in("min_axis_baseline_mm", {10, 100, "mm"}) * kMm;
  c.axis_baseline_tolerance = t.number_in("axis_baseline_tolerance_mm", {0.05, 5, "mm"}) * kMm;
  c.max_axis_sigma = t.number_in("max_axis_sigma_deg", {0.05, 2, "deg"}) * deg;
  c.max_age_days = t.number_in("max_age_days", {1, 365, "days"});
  t.finish();
  return c;
}

}  // namespace

CalibrationLimits load_calibration_limits(const std::string& path) { return read(config::TomlDocument::parse_file(path)); }
CalibrationLimits parse_calibration_limits(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name));
}

}  // namespace pcnl::reg
