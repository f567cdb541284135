// The [calibration] table of config/registration.toml (every key probed below, above, NaN, ±inf
// and 1e308 as test_config_ranges.cpp does; the shipped file gives the spec's defaults) and the
// calibration file of spec §5.4 (exact write → load round trip, hash re-checked on load).
#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "src/config/toml_table.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/calibration_file.hpp"
#include "src/reg/reg_config.hpp"
#include "test/support/kin_fixtures.hpp"
#include "test/support/pivot_fixture.hpp"

namespace pcnl::reg {
namespace {

using pcnl::testing::replaced;
using pcnl::testing::repo_text;
using ::testing::HasSubstr;

constexpr const char* kFile = "config/registration.toml";

struct LimitCase {
  const char* from;  ///< the shipped text holding the value
  const char* key;   ///< under [calibration]
  double lo, hi;
  const char* unit;
  bool whole = false;
  bool tied = false;  ///< max_residual_mm ≥ max_residual_rms_mm: a bound may not load on its own
};

const LimitCase kLimits[] = {
    {"min_poses = 4", "min_poses", 4, 32, "poses", true},
    {"min_spread_deg = 30", "min_spread_deg", 10, 120, "deg"},
    {"min_conditioning = 0.2", "min_conditioning", 0.05, 0.9, ""},
    {"max_residual_rms_mm = 0.5", "max_residual_rms_mm", 0.02, 2, "mm", false, true},
    {"max_residual_mm = 1.0", "max_residual_mm", 0.05, 5, "mm", false, true},
    {"max_tip_sigma_mm = 0.3", "max_tip_sigma_mm", 0.01, 2, "mm"},
    {"outlier_factor = 3", "outlier_factor", 2, 10, ""},
    {"outlier_min_mm = 0.5", "outlier_min_mm", 0.05, 5, "mm"},
    {"design_tolerance_mm = 10", "design_tolerance_mm", 0.5, 50, "mm"},
    {"design_line_tolerance_mm = 1.0", "design_line_tolerance_mm", 0.05, 5, "mm"},
    {"design_axis_tolerance_deg = 3", "design_axis_tolerance_deg", 0.1, 10, "deg"},
    {"min_axis_baseline_mm = 20", "min_axis_baseline_mm", 10, 100, "mm"},
    {"axis_baseline_tolerance_mm = 0.5", "axis_baseline_tolerance_mm", 0.05, 5, "mm"},
    {"max_axis_sigma_deg = 0.3", "max_axis_sigma_deg", 0.05, 2, "deg"},
    {"max_age_days = 30", "max_age_days", 1, 365, "days"},
};

std::string with_value(const LimitCase& c, const std::string& v) {
  std::string to = c.from;
  to = to.substr(0, to.find('=') + 2) + v;
  return replaced(repo_text(kFile), c.from, to);
}

std::string error_of(const std::string& text) {
  try {
    parse_calibration_limits(text, kFile);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(CalibrationLimits, TheShippedFileGivesTheSpecDefaults) {
  // GIVEN config/registration.toml  WHEN loaded  THEN every limit is the spec's §2.3 default, in SI
  const CalibrationLimits c = load_calibration_limits(pcnl::testing::repo_path(kFile));
  const CalibrationLimits d;
  EXPECT_EQ(c.min_poses, 4);
  EXPECT_DOUBLE_EQ(c.min_spread, d.min_spread);
  EXPECT_DOUBLE_EQ(c.min_conditioning, 0.2);
  EXPECT_DOUBLE_EQ(c.max_residual_rms, 0.5e-3);
  EXPECT_DOUBLE_EQ(c.max_residual, 1.0e-3);
  EXPECT_DOUBLE_EQ(c.max_tip_sigma, 0.3e-3);
  EXPECT_DOUBLE_EQ(c.design_tolerance, 10e-3);
  EXPECT_DOUBLE_EQ(c.design_axis_tolerance, d.design_axis_tolerance);
  EXPECT_DOUBLE_EQ(c.design_line_tolerance, 1e-3);
  EXPECT_DOUBLE_EQ(c.max_axis_sigma, d.max_axis_sigma);
  EXPECT_DOUBLE_EQ(c.max_age_days, 30);
}

TEST(CalibrationLimits, EveryKeyOutsideItsRangeIsRefusedAtTheValue) {
  for (const LimitCase& c : kLimits) {
    SCOPED_TRACE(c.key);
    const std::string range = config::range_text({c.lo, c.hi, c.unit});
    const std::string expected = std::string("calibration.") + c.key + ": expected a " + (c.whole ? "whole number" : "value") +
                                 " in " + range + ", found ";
    const double step = c.whole ? 1.0 : (c.hi - c.lo) * 1e-3;
    // GIVEN a value just below, just above, NaN, ±inf, 1e308  THEN refused with the range
    for (const std::string& v : {config::format_number(c.lo - step), config::format_number(c.hi + step), std::string("nan"),
                                 std::string("inf"), std::string("-inf"), std::string("1e308")}) {
      EXPECT_THAT(error_of(with_value(c, v)), HasSubstr(expected)) << v;
    }
    // AND the bounds themselves load (a tied key: the one its tie admits)
    if (!c.tied) {
      EXPECT_EQ(error_of(with_value(c, config::format_number(c.lo))), "(no error)");
      EXPECT_EQ(error_of(with_value(c, config::format_number(c.hi))), "(no error)");
    }
  }
}

TEST(CalibrationLimits, AMaxResidualBelowTheRmsLimitIsRefused) {
  // GIVEN max_residual_mm 0.4 under max_residual_rms_mm 0.5  THEN refused at max_residual_mm
  EXPECT_THAT(error_of(replaced(repo_text(kFile), "max_residual_mm = 1.0", "max_residual_mm = 0.4")),
              HasSubstr("calibration.max_residual_mm: expected at least max_residual_rms_mm (0.5), found 0.4"));
}

TEST(CalibrationLimits, AnUnknownKeyIsRefusedAndOtherTablesAreLeftToTheirLoaders) {
  // GIVEN a typo in [calibration], then a [registration] table beside it
  EXPECT_THAT(error_of(replaced(repo_text(kFile), "max_age_days", "max_age_dayz")), HasSubstr("unknown key"));
  // The shipped file holds [registration] too: the paired-point loader's (src/reg/registration_limits).
  ASSERT_NE(repo_text(kFile).find("[registration]"), std::string::npos);
  EXPECT_EQ(error_of(repo_text(kFile)), "(no error)");
}

CalibrationRecord sample_record() {
  CalibrationRecord r;
  r.created = "2026-05-04T09:12:44Z";
  r.tool = "18G \"needle\"";
  r.tool_id = "needle-01", r.robot = "Meca500 R3", r.robot_serial = "M500-0042";
  r.tip_in_flange_mm = {0.1, 1.0 / 3.0, 150.00000000000003};
  r.axis_in_flange = {0.0, -std::sin(0.01), std::cos(0.01)};
  r.x_in_flange = {1.0, 0.0, -0.0};
  r.divot_in_base_mm = {250.123456789, -30.5, 1e-20};
  r.quality = {8, 0.123, 0.25, 61.7, 0.3, {0.11, 0.1, 0.05}, 150.0, 0.4};
  for (int k = 0; k < 9; ++k) {
    r.poses.push_back({{10.0 * k, -20.1, 30.0 / 7.0, 0.0, M_PI, -180.0},
                       k < 8 ? "tip" : "axis",
                       "2026-05-04T09:1" + std::to_string(k) + ":00Z"});
  }
  return r;
}

void expect_same(const CalibrationRecord& a, const CalibrationRecord& b) {
  EXPECT_EQ(a.created, b.created);
  EXPECT_EQ(a.tool, b.tool);
  EXPECT_EQ(a.robot_serial, b.robot_serial);
  EXPECT_EQ(a.method, b.method);
  EXPECT_EQ(a.axis_method, b.axis_method);
  EXPECT_EQ(a.tip_in_flange_mm, b.tip_in_flange_mm);
  EXPECT_EQ(a.axis_in_flange, b.axis_in_flange);
  EXPECT_EQ(a.x_in_flange, b.x_in_flange);
  EXPECT_EQ(a.divot_in_base_mm, b.divot_in_base_mm);
  EXPECT_EQ(a.quality.tip_sigma_mm, b.quality.tip_sigma_mm);
  EXPECT_EQ(a.quality.residual_rms_mm, b.quality.residual_rms_mm);
  EXPECT_EQ(a.quality.spread_deg, b.quality.spread_deg);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (std::size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].joints_deg, b.poses[i].joints_deg);
    EXPECT_EQ(a.poses[i].stage, b.poses[i].stage);
    EXPECT_EQ(a.poses[i].time, b.poses[i].time);
  }
}

TEST(CalibrationFile, WriteThenLoadIsExactAndTheHashMatches) {
  // GIVEN a record with numbers that need all 17 digits  WHEN written to a file and loaded
  const CalibrationRecord rec = sample_record();
  const std::string path =
      (std::filesystem::temp_directory_path() / ("pcnl_calibration_" + std::to_string(::getpid()) + ".toml")).string();
  write_calibration(path, rec);
  const CalibrationRecord back = load_calibration(path);
  std::filesystem::remove(path);
  // THEN every field is the same double, string and count, and the hash is the record's
  expect_same(rec, back);
  EXPECT_EQ(back.hash, calibration_hash(rec));
  EXPECT_EQ(calibration_text(back), calibration_text(rec));
}

TEST(CalibrationFile, AnEditedValueIsRefusedByTheHashNamingBothValues) {
  // GIVEN a written file with one tip coordinate changed by hand
  const CalibrationRecord rec = sample_record();
  const std::string text =
      replaced(calibration_text(rec), "tip_in_flange_mm = [0.10000000000000001", "tip_in_flange_mm = [0.20000000000000001");
  // THEN refused at calibration.hash, quoting the computed and the stored hash
  try {
    parse_calibration(text, "cal.toml");
    FAIL() << "no error";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key(), "calibration.hash");
    EXPECT_THAT(e.detail(), HasSubstr("found \"" + plan::hash_hex(calibration_hash(rec)) + "\""));
    EXPECT_THAT(e.detail(), HasSubstr("the file was edited or damaged"));
  }
}

TEST(CalibrationFile, AWrongFormatStageOrPoseCountIsRefused) {
  const std::string text = calibration_text(sample_record());
  auto err = [](const std::string& t) {
    try {
      parse_calibration(t, "cal.toml");
    } catch (const config::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  // GIVEN another format, an unknown stage, a missing tip pose, a non-UTC time  THEN each refused at its key
  EXPECT_THAT(err(replaced(text, "\"pcnl-tool-calibration\"", "\"pcnl-registration\"")), HasSubstr("calibration.format"));
  EXPECT_THAT(err(replaced(text, "stage = \"axis\"", "stage = \"shaft\"")), HasSubstr("expected \"tip\" or \"axis\""));
  EXPECT_THAT(err(replaced(text, "poses = 8", "poses = 7")), HasSubstr("calibration.pose"));
  EXPECT_THAT(err(replaced(text, "created = \"2026-05-04T09:12:44Z\"", "created = \"2026-05-04 09:12\"")),
              HasSubstr("calibration.created: expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ"));
}

TEST(CalibrationFile, TheResultOfAPivotFillsTheRecordInMillimetresAndDegrees) {
  // GIVEN an accepted noise-free calibration  WHEN its result is put in a record
  const test::PivotTruth truth;
  const PivotResult r = calibrate_pivot(test::seated(test::cone(8, 30), truth), CalibrationLimits{}, test::straight_design(),
                                        AxisMethod::two_point);
  ASSERT_TRUE(r.accepted()) << r.reason;
  CalibrationRecord rec;
  set_result(rec, r, Vec3::UnitZ(), Vec3::UnitX(), 0.0);
  // THEN the tip and divot are in mm, the spread in degrees
  EXPECT_NEAR(rec.tip_in_flange_mm[2], 150.0, 1e-6);
  EXPECT_NEAR(rec.divot_in_base_mm[0], 250.0, 1e-6);
  EXPECT_NEAR(rec.quality.spread_deg, 60.0, 1e-9);
  EXPECT_EQ(rec.quality.poses, 8);
}

}  // namespace
}  // namespace pcnl::reg
