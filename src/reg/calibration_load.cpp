// The loader of the tool calibration file (calibration_file.hpp): strict keys, types and ranges,
// then the hash recomputed over what was read and compared with the stored one.
#include <cmath>

#include "src/config/toml_table.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/utc_time.hpp"

namespace pcnl::reg {

namespace {

using config::Range;
using config::TomlTable;

std::string one_of(TomlTable& t, std::string_view key, const char* a, const char* b) {
  const std::string v = t.string(key);
  if (v != a && v != b) t.fail(key, std::string("expected \"") + a + "\" or \"" + b + "\", found \"" + v + "\"");
  return v;
}

std::array<double, 3> unit_vector(TomlTable& t, std::string_view key) {
  const auto v = t.numbers_in<3>(key, Range{-1.0, 1.0, ""});
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(std::abs(n - 1.0) <= 1e-6)) t.fail(key, "expected a unit vector, found one of length " + config::format_number(n));
  return v;
}

/// A UTC time at `key`, refused when not a real one or (with a clock) in the future.
std::string utc_time(TomlTable& t, std::string_view key, const std::int64_t* now_s) {
  std::int64_t s = 0;
  std::string v = read_utc(t, key, s);
  refuse_future(t, key, s, now_s);
  return v;
}

void read_identity(TomlTable& c, CalibrationRecord& r, const std::int64_t* now_s) {
  const std::string format = c.string("format");
  if (format != kCalibrationFormat) {
    c.fail("format", std::string("expected \"") + kCalibrationFormat + "\", found \"" + format + "\"");
  }
  r.version = static_cast<int>(c.integer("version", kCalibrationVersion, kCalibrationVersion));
  r.created = utc_time(c, "created", now_s);
  r.tool = c.string("tool"), r.tool_id = c.string("tool_id");
  r.robot = c.string("robot"), r.robot_serial = c.string("robot_serial");
  r.method = one_of(c, "method", "pivot", "design");
  r.axis_method = one_of(c, "axis_method", "two-point", "design");
}

void read_geometry(TomlTable& c, CalibrationRecord& r) {
  r.tip_in_flange_mm = c.numbers_in<3>("tip_in_flange_mm", Range{-500, 500, "mm"});
  r.axis_in_flange = unit_vector(c, "axis_in_flange");
  r.x_in_flange = unit_vector(c, "x_in_flange");
  const auto& u = r.axis_in_flange;
  const auto& x = r.x_in_flange;
  const double dot = u[0] * x[0] + u[1] * x[1] + u[2] * x[2];
  if (!(std::abs(dot) <= 1e-6))
    c.fail("x_in_flange", "expected a vector ⟂ axis_in_flange, found x·u = " + config::format_number(dot));
  r.divot_in_base_mm = c.numbers_in<3>("divot_in_base_mm", Range{-1000, 1000, "mm"});
}

void read_quality(TomlTable& q, CalibrationQuality& k) {
  k.poses = static_cast<int>(q.integer_in("poses", Range{0, kMaxPivotPoses, "poses"}));
  k.residual_rms_mm = q.number_in("residual_rms_mm", Range{0, 100, "mm"});
  k.residual_max_mm = q.number_in("residual_max_mm", Range{0, 100, "mm"});
  k.spread_deg = q.number_in("spread_deg", Range{0, 180, "deg"});
  k.conditioning = q.number_in("conditioning", Range{0, 1, ""});
  k.tip_sigma_mm = q.numbers_in<3>("tip_sigma_mm", Range{0, 100, "mm"});
  k.length_mm = q.number_in("length_mm", Range{0, 1000, "mm"});
  k.axis_vs_design_deg = q.number_in("axis_vs_design_deg", Range{0, 180, "deg"});
  q.finish();
}

void read_poses(TomlTable& c, CalibrationRecord& r, const std::int64_t* now_s) {
  int tip_poses = 0;
  for (TomlTable& p : c.tables_or_empty("pose")) {
    CalibrationPoseRecord rec;
    rec.joints_deg = p.numbers_in<6>("joints_deg", Range{-36000, 36000, "deg"});
    rec.stage = one_of(p, "stage", "tip", "axis");
    rec.time = utc_time(p, "time", now_s);
    p.finish();
    tip_poses += rec.stage == "tip";
    r.poses.push_back(rec);
  }
  if (r.method == "pivot" && tip_poses != r.quality.poses) {
    c.fail("pose", "expected " + std::to_string(r.quality.poses) +
                       " [[calibration.pose]] with stage \"tip\" (quality.poses), found " + std::to_string(tip_poses));
  }
}

CalibrationRecord read(const config::TomlDocument& doc, const std::int64_t* now_s) {
  TomlTable root = TomlTable::root(doc);
  TomlTable c = root.table("calibration");
  CalibrationRecord r;
  read_identity(c, r, now_s);
  const std::string stored = c.string("hash");
  read_geometry(c, r);
  TomlTable q = c.table("quality");
  read_quality(q, r.quality);
  read_poses(c, r, now_s);
  c.finish();
  root.finish();
  r.hash = calibration_hash(r);
  if (stored != plan::hash_hex(r.hash)) {
    c.fail("hash", "expected " + plan::hash_hex(r.hash) + " (computed over the file's fields), found \"" + stored +
                       "\": the file was edited or damaged — calibrate again");
  }
  return r;
}

}  // namespace

CalibrationRecord load_calibration(const std::string& path) { return read(config::TomlDocument::parse_file(path), nullptr); }
CalibrationRecord parse_calibration(const std::string& text, const std::string& name) {
  return read(config::TomlDocument::parse_string(text, name), nullptr);
}
CalibrationRecord load_calibration(const std::string& path, std::int64_t now_s) {
  return read(config::TomlDocument::parse_file(path), &now_s);
}
CalibrationRecord parse_calibration(const std::string& text, const std::string& name, std::int64_t now_s) {
  return read(config::TomlDocument::parse_string(text, name), &now_s);
}

}  // namespace pcnl::reg
