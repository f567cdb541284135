// The [registration] table of config/registration.toml (src/reg/registration_limits.cpp): the
// shipped file loads with the spec's §3.6 defaults; each key below its range, above it, NaN, ±inf
// and 1e308 is refused with "file:line:col: registration.key: expected a value in [a, b] unit,
// found v" at the value itself, as docs/config-ranges.md lists them; the bounds themselves load;
// a missing, misspelt or unknown key and a point limit below the RMS limit are refused; the tool
// calibration's [calibration] table beside it is left to its own loader.
#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "src/config/toml_table.hpp"
#include "src/reg/registration_limits.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::reg {
namespace {

constexpr const char* kFile = "config/registration.toml";

std::string error_of(const std::string& text) {
  try {
    parse_registration_limits(text, kFile);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

struct Key {
  const char* key;   ///< under [registration]
  const char* from;  ///< the shipped text holding the value ("key = v")
  double lo, hi;
  const char* unit;
  bool whole = false;
};

const Key kKeys[] = {
    {"min_fiducials", "min_fiducials = 4", 4, 16, "fiducials", true},
    {"fle_assumed_mm", "fle_assumed_mm = 0.5", 0.05, 3, "mm"},
    {"max_fre_rms_mm", "max_fre_rms_mm = 1.0", 0.1, 5, "mm"},
    {"max_fre_point_mm", "max_fre_point_mm = 1.5", 0.1, 5, "mm"},
    {"max_predicted_tre_mm", "max_predicted_tre_mm = 2.0", 0.1, 5, "mm"},
    {"max_check_error_mm", "max_check_error_mm = 2.0", 0.1, 5, "mm"},
    {"loo_factor", "loo_factor = 3", 2, 10, ""},
    {"loo_min_mm", "loo_min_mm = 1.0", 0.1, 5, "mm"},
    {"max_age_min", "max_age_min = 240", 1, 1440, "min"},
};

/// The shipped text with `k`'s value replaced by `value`; `at` receives the value's offset.
std::string with_value(const Key& k, const std::string& value, std::size_t* at = nullptr) {
  std::string text = testing::repo_text(kFile);
  const std::size_t pos = text.find(k.from);
  EXPECT_NE(pos, std::string::npos) << k.from;
  const std::string head = std::string(k.key) + " = ";
  text.replace(pos, std::string(k.from).size(), head + value);
  if (at) *at = pos + head.size();
  return text;
}

std::string location(const std::string& text, std::size_t at) {
  const int line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
  const std::size_t start = text.rfind('\n', at - 1);
  const int column = static_cast<int>(at - (start == std::string::npos ? 0 : start + 1)) + 1;
  return std::string(kFile) + ":" + std::to_string(line) + ":" + std::to_string(column);
}

std::string range_of(const Key& k) {
  const std::string s = "[" + config::format_number(k.lo) + ", " + config::format_number(k.hi) + "]";
  return *k.unit ? s + " " + k.unit : s;
}

TEST(RegistrationLimits, GIVEN_the_shipped_file_WHEN_loading_THEN_it_holds_the_spec_defaults_in_SI) {
  const RegistrationLimits l = load_registration_limits(testing::repo_path(kFile));
  const RegistrationLimits d;
  EXPECT_EQ(l.min_fiducials, 4);
  EXPECT_DOUBLE_EQ(l.fle_assumed, 0.5e-3);
  EXPECT_DOUBLE_EQ(l.max_fre_rms, 1.0e-3);
  EXPECT_DOUBLE_EQ(l.max_fre_point, 1.5e-3);
  EXPECT_DOUBLE_EQ(l.max_predicted_tre, 2.0e-3);
  EXPECT_DOUBLE_EQ(l.max_check_error, 2.0e-3);
  EXPECT_DOUBLE_EQ(l.loo_factor, 3.0);
  EXPECT_DOUBLE_EQ(l.loo_min, 1.0e-3);
  EXPECT_DOUBLE_EQ(l.max_age, 240 * 60.0);
  // The struct's defaults are the same numbers (code that builds limits without the file).
  EXPECT_EQ(d.min_fiducials, l.min_fiducials);
  EXPECT_DOUBLE_EQ(d.fle_assumed, l.fle_assumed);
  EXPECT_DOUBLE_EQ(d.max_fre_point, l.max_fre_point);
  EXPECT_DOUBLE_EQ(d.max_age, l.max_age);
}

TEST(RegistrationLimits, GIVEN_a_value_outside_its_range_WHEN_loading_THEN_file_line_key_range_and_value_are_named) {
  for (const Key& k : kKeys) {
    const double step = k.whole ? 1.0 : std::max((k.hi - k.lo) * 0.01, k.lo * 0.01);
    std::vector<std::pair<std::string, std::string>> probes = {
        {config::format_number(k.lo - step), config::format_number(k.lo - step)},
        {config::format_number(k.hi + step), config::format_number(k.hi + step)},
        {"nan", "nan"},
        {"inf", "inf"},
        {"-inf", "-inf"},
        {"1e308", "1e+308"}};
    if (k.whole) probes.push_back({"4.5", "4.5"});
    for (const auto& [value, found] : probes) {
      std::size_t at = 0;
      const std::string text = with_value(k, value, &at);
      const std::string expected = location(text, at) + ": registration." + k.key + ": expected " +
                                   (k.whole ? "a whole number" : "a value") + " in " + range_of(k) + ", found ";
      const std::string msg = error_of(text);
      EXPECT_EQ(msg.substr(0, expected.size()), expected) << k.key << " = " << value << ": " << msg;
      const std::string rest = msg.size() > expected.size() ? msg.substr(expected.size()) : "";
      EXPECT_TRUE(rest == found || (found == "nan" && rest == "-nan")) << k.key << " = " << value << ": " << msg;
    }
  }
}

TEST(RegistrationLimits, GIVEN_the_range_bounds_WHEN_loading_THEN_each_loads) {
  for (const Key& k : kKeys) {
    for (const double v : {k.lo, k.hi}) {
      std::string text = with_value(k, k.whole ? std::to_string(static_cast<long long>(v)) : config::format_number(v));
      // The point limit is tied to the RMS limit (point ≥ RMS): probe each against the other's extreme.
      if (std::string(k.key) == "max_fre_rms_mm")
        text = testing::replaced(text, "max_fre_point_mm = 1.5", "max_fre_point_mm = 5");
      if (std::string(k.key) == "max_fre_point_mm")
        text = testing::replaced(text, "max_fre_rms_mm = 1.0", "max_fre_rms_mm = 0.1");
      EXPECT_EQ(error_of(text), "(no error)") << k.key << " = " << v;
    }
  }
}

TEST(RegistrationLimits, GIVEN_a_point_limit_below_the_RMS_limit_WHEN_loading_THEN_refused_at_the_point_limit) {
  const std::string text = testing::replaced(testing::repo_text(kFile), "max_fre_point_mm = 1.5", "max_fre_point_mm = 0.8");
  const std::string msg = error_of(text);
  EXPECT_NE(msg.find("registration.max_fre_point_mm: expected at least max_fre_rms_mm (1), found 0.8"), std::string::npos) << msg;
  EXPECT_EQ(msg.rfind(kFile, 0), 0u) << msg;
}

TEST(RegistrationLimits, GIVEN_a_missing_or_misspelt_key_WHEN_loading_THEN_it_is_named) {
  const std::string shipped = testing::repo_text(kFile);
  const std::string missing = error_of(testing::replaced(shipped, "loo_min_mm = 1.0", ""));
  EXPECT_NE(missing.find("registration.loo_min_mm"), std::string::npos) << missing;
  const std::string typo = error_of(testing::replaced(shipped, "loo_min_mm = 1.0", "loo_mni_mm = 1.0"));
  EXPECT_NE(typo.find("registration.loo_mni_mm: unknown key (did you mean 'loo_min_mm'?)"), std::string::npos) << typo;
  const std::string extra = error_of(shipped + "\n[registraton]\nmin_fiducials = 4\n");
  EXPECT_NE(extra.find("registraton: unknown key"), std::string::npos) << extra;
}

TEST(RegistrationLimits, GIVEN_the_calibration_table_beside_it_WHEN_loading_THEN_it_is_left_to_its_own_loader) {
  // The shipped file holds both tables; [calibration] is the pivot loader's (src/reg/reg_config).
  const std::string text = testing::repo_text(kFile);
  ASSERT_NE(text.find("[calibration]"), std::string::npos);
  EXPECT_EQ(error_of(text), "(no error)");
  EXPECT_NE(error_of("[calibration]\nmin_poses = 4\n").find("registration"), std::string::npos);
}

}  // namespace
}  // namespace pcnl::reg
