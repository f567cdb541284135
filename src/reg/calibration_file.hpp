// The tool calibration file of specs/registration.md §5.4: `[calibration]` (identity, method, the
// calibrated tip, axis, roll reference and divot), `[calibration.quality]` (the figures of the
// solve) and `[[calibration.pose]]` (the raw joint records, so the solve can be repeated offline).
// The record holds the file's own units (mm, deg), so write → load is exact. `hash` is FNV-1a 64
// (src/config/fnv1a.hpp, the scenario hash's function) over the canonical text of every field but
// itself — numbers as %.17g, in a fixed order — and the loader recomputes and compares it: an
// edited or damaged file is refused naming both values. write_calibration() is the one function
// of src/reg that writes a file; times come from the caller (src/ reads no clock).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "src/reg/pivot.hpp"

namespace pcnl::reg {

inline constexpr const char* kCalibrationFormat = "pcnl-tool-calibration";
inline constexpr int kCalibrationVersion = 1;

struct CalibrationPoseRecord {
  std::array<double, 6> joints_deg{};
  std::string stage = "tip";  ///< "tip" | "axis" (the second point of the two-point method)
  std::string time;           ///< UTC ISO 8601, 2026-05-04T09:12:44Z
};

struct CalibrationQuality {
  int poses = 0;
  double residual_rms_mm = 0.0;
  double residual_max_mm = 0.0;
  double spread_deg = 0.0;
  double conditioning = 0.0;
  std::array<double, 3> tip_sigma_mm{};  ///< 1σ along the principal axes, descending
  double length_mm = 0.0;                ///< usable shaft length
  double axis_vs_design_deg = 0.0;
};

struct CalibrationRecord {
  int version = kCalibrationVersion;
  std::string created;     ///< UTC ISO 8601
  std::uint64_t hash = 0;  ///< set by the loader (and by write_calibration's text)
  std::string tool, tool_id, robot, robot_serial;
  std::string method = "pivot";           ///< "pivot" | "design"
  std::string axis_method = "two-point";  ///< "two-point" | "design"
  std::array<double, 3> tip_in_flange_mm{};
  std::array<double, 3> axis_in_flange{0, 0, 1};  ///< unit, toward insertion
  std::array<double, 3> x_in_flange{1, 0, 0};     ///< unit, ⟂ axis
  std::array<double, 3> divot_in_base_mm{};
  CalibrationQuality quality;
  std::vector<CalibrationPoseRecord> poses;
};

/// The tip, divot and quality figures of an accepted pivot calibration, and the axis (two-point
/// or design) with its roll reference and angle to the design, in the record's units. Identity,
/// times, methods, `quality.length_mm` and the pose records stay the caller's.
void set_result(CalibrationRecord& rec, const PivotResult& tip, const Vec3& axis, const Vec3& roll_x, double axis_vs_design);

/// FNV-1a 64 over the canonical text of every field except `hash`.
std::uint64_t calibration_hash(const CalibrationRecord& rec);
/// The file's text, its hash computed here (rec.hash is ignored).
std::string calibration_text(const CalibrationRecord& rec);
/// Writes calibration_text(rec) to `path`; throws std::runtime_error naming the file.
void write_calibration(const std::string& path, const CalibrationRecord& rec);

/// Reads and checks a calibration file: every key, its type and range, the format and version,
/// the hash, every time a real UTC one (src/reg/utc_time.hpp). Throws config::ConfigError naming
/// file, key and value. With `now_s` (UTC seconds, the caller's clock) a time more than
/// kClockSkew after it is refused too; without, nothing is compared with now (offline reading).
CalibrationRecord load_calibration(const std::string& path);
CalibrationRecord parse_calibration(const std::string& text, const std::string& name);
CalibrationRecord load_calibration(const std::string& path, std::int64_t now_s);
CalibrationRecord parse_calibration(const std::string& text, const std::string& name, std::int64_t now_s);

}  // namespace pcnl::reg
