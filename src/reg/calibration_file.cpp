#include "src/reg/calibration_file.hpp"

#include <cmath>

#include "src/config/fnv1a.hpp"
#include "src/config/toml_table.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/record_text.hpp"
#include "src/reg/transform.hpp"

namespace pcnl::reg {

namespace {

using config::TomlTable;

/// Every field but the hash, in the file's order, to a sink with section/str/integer/num/vec.
template <class Sink>
void emit(const CalibrationRecord& r, Sink& out) {
  out.section("calibration");
  out.str("format", kCalibrationFormat);
  out.integer("version", r.version);
  out.str("created", r.created);
  out.after_created();
  out.str("tool", r.tool), out.str("tool_id", r.tool_id), out.str("robot", r.robot), out.str("robot_serial", r.robot_serial);
  out.str("method", r.method), out.str("axis_method", r.axis_method);
  out.vec("tip_in_flange_mm", r.tip_in_flange_mm.data(), 3);
  out.vec("axis_in_flange", r.axis_in_flange.data(), 3);
  out.vec("x_in_flange", r.x_in_flange.data(), 3);
  out.vec("divot_in_base_mm", r.divot_in_base_mm.data(), 3);
  const CalibrationQuality& q = r.quality;
  out.section("calibration.quality");
  out.integer("poses", q.poses);
  out.num("residual_rms_mm", q.residual_rms_mm), out.num("residual_max_mm", q.residual_max_mm);
  out.num("spread_deg", q.spread_deg), out.num("conditioning", q.conditioning);
  out.vec("tip_sigma_mm", q.tip_sigma_mm.data(), 3);
  out.num("length_mm", q.length_mm), out.num("axis_vs_design_deg", q.axis_vs_design_deg);
  for (const CalibrationPoseRecord& p : r.poses) {
    out.section("[calibration.pose]");
    out.vec("joints_deg", p.joints_deg.data(), 6);
    out.str("stage", p.stage), out.str("time", p.time);
  }
}

std::array<double, 3> mm(const Vec3& v) { return {v.x() * 1e3, v.y() * 1e3, v.z() * 1e3}; }
std::array<double, 3> arr(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

}  // namespace

void set_result(CalibrationRecord& rec, const PivotResult& tip, const Vec3& axis, const Vec3& roll_x, double axis_vs_design) {
  rec.tip_in_flange_mm = mm(tip.tip);
  rec.divot_in_base_mm = mm(tip.divot);
  rec.axis_in_flange = arr(axis);
  rec.x_in_flange = arr(roll_x);
  CalibrationQuality& q = rec.quality;
  q.poses = tip.poses;
  q.residual_rms_mm = tip.residual_rms * 1e3;
  q.residual_max_mm = tip.residual_max * 1e3;
  q.spread_deg = kin::rad_to_deg(tip.geometry.spread);
  q.conditioning = tip.geometry.conditioning;
  q.tip_sigma_mm = mm(tip.tip_sigma);
  q.axis_vs_design_deg = kin::rad_to_deg(axis_vs_design);
}

std::uint64_t calibration_hash(const CalibrationRecord& rec) {
  CanonicalText c(false);
  emit(rec, c);
  return config::fnv1a64(c.s);
}

std::string calibration_text(const CalibrationRecord& rec) {
  TomlText t("# Tool calibration (specs/registration.md §5.4). Written by pcnl; the hash covers every field.\n",
             calibration_hash(rec));
  emit(rec, t);
  return t.s;
}

void write_calibration(const std::string& path, const CalibrationRecord& rec) {
  write_record_file(path, calibration_text(rec), "the calibration");
}

}  // namespace pcnl::reg
