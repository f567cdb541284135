// The shared parser of typed lengths and angles (tools/common/cli): a number with an optional
// unit suffix, read into SI, range-checked, every refusal naming the option, the text and what
// was expected. The tools' own tests show it through their options; these pin its edges.
#include <string>

#include <gtest/gtest.h>

#include "tools/common/cli.hpp"

namespace {

using pcnl::cli::Dim;
using pcnl::cli::parse_quantities;
using pcnl::cli::parse_quantity;
using pcnl::cli::Range;
using pcnl::cli::Unit;
using pcnl::cli::UsageError;

constexpr Range kWide{-100.0, 100.0};
constexpr double kPi = 3.14159265358979323846;

std::string refusal(const std::string& text, Dim dim, Unit bare = Unit::mm, Range range = kWide) {
  try {
    parse_quantity(text, dim, bare, range, "--x");
  } catch (const UsageError& e) {
    return e.what();
  }
  return "(accepted)";
}

// GIVEN a bare number WHEN parsed THEN it is in the bare unit (mm, deg by default; m, rad with --m, --rad).
TEST(CliUnits, ABareNumberIsInTheBareUnit) {
  EXPECT_DOUBLE_EQ(parse_quantity("12", Dim::length, Unit::mm, kWide, "--x"), 0.012);
  EXPECT_DOUBLE_EQ(parse_quantity("12", Dim::length, Unit::m, kWide, "--x"), 12.0);
  EXPECT_DOUBLE_EQ(parse_quantity("90", Dim::angle, Unit::deg, kWide, "--x"), kPi / 2);
  EXPECT_DOUBLE_EQ(parse_quantity("1.5", Dim::angle, Unit::rad, kWide, "--x"), 1.5);
}

// GIVEN each suffix WHEN parsed THEN it overrides the bare unit; spaces and a leading + are allowed.
TEST(CliUnits, EverySuffixIsReadInItsUnit) {
  EXPECT_DOUBLE_EQ(parse_quantity("12mm", Dim::length, Unit::m, kWide, "--x"), 0.012);
  EXPECT_DOUBLE_EQ(parse_quantity("0.012m", Dim::length, Unit::mm, kWide, "--x"), 0.012);
  EXPECT_DOUBLE_EQ(parse_quantity("90deg", Dim::angle, Unit::rad, kWide, "--x"), kPi / 2);
  EXPECT_DOUBLE_EQ(parse_quantity("1.5rad", Dim::angle, Unit::deg, kWide, "--x"), 1.5);
  EXPECT_DOUBLE_EQ(parse_quantity(" +12 mm ", Dim::length, Unit::m, kWide, "--x"), 0.012);
  EXPECT_DOUBLE_EQ(parse_quantity("-1e1mm", Dim::length, Unit::m, kWide, "--x"), -0.01);
}

// GIVEN an unknown suffix, the other dimension's suffix, no number or a non-finite one WHEN
// parsed THEN the refusal names the option, the text and the accepted units.
TEST(CliUnits, ABadSuffixOrNumberIsRefusedNamingWhatWasExpected) {
  EXPECT_EQ(refusal("90x", Dim::angle, Unit::deg),
            "--x: '90x': expected a number with an optional unit deg|rad (a bare number is deg)");
  for (const char* bad : {"12deg", "12mmm", "12 m m", "mm", "", "1e", "inf", "nan", "0x10", "12,5"}) {
    EXPECT_NE(refusal(bad, Dim::length).find("expected a number with an optional unit mm|m"), std::string::npos) << bad;
  }
  EXPECT_NE(refusal("1mm", Dim::angle, Unit::deg).find("optional unit deg|rad"), std::string::npos);
}

// GIVEN a value outside the range WHEN parsed THEN refused in the human unit, whatever unit it was typed in.
TEST(CliUnits, OutOfRangeIsRefusedInTheHumanUnit) {
  EXPECT_EQ(refusal("0.5m", Dim::length, Unit::mm, {0.0, 0.15}), "--x: '0.5m': expected a value in [0, 150] mm, found 500 mm");
  EXPECT_EQ(refusal("1rad", Dim::angle, Unit::deg, {-kPi / 4, kPi / 4}),
            "--x: '1rad': expected a value in [-45, 45] deg, found 57.2958 deg");
  EXPECT_EQ(refusal("150", Dim::length, Unit::mm, {0.0, 0.15}), "(accepted)") << "the range includes its ends";
}

// GIVEN a list WHEN parsed THEN each element takes its own suffix; a wrong count is named.
TEST(CliUnits, AListTakesASuffixPerValueAndNamesAWrongCount) {
  const auto v = parse_quantities("1,2mm,0.003m", 3, Dim::length, Unit::mm, kWide, "--tip", "x,y,z");
  EXPECT_DOUBLE_EQ(v[0], 0.001);
  EXPECT_DOUBLE_EQ(v[1], 0.002);
  EXPECT_DOUBLE_EQ(v[2], 0.003);
  try {
    parse_quantities("1,2", 3, Dim::length, Unit::mm, kWide, "--tip", "x,y,z");
    FAIL() << "accepted two values";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--tip: expected 3 values x,y,z [mm unless suffixed mm|m], found '1,2' (2 values)");
  }
}

// GIVEN SI values WHEN shown to people THEN in mm and deg, round-off below a millionth dropped.
TEST(CliUnits, HumanFiguresAreMillimetresAndDegrees) {
  EXPECT_EQ(pcnl::cli::human(0.238, Dim::length), "238");
  EXPECT_EQ(pcnl::cli::human(5.3e-18, Dim::length), "0");
  EXPECT_EQ(pcnl::cli::human(-1e-18, Dim::length), "0");
  EXPECT_EQ(pcnl::cli::human(kPi / 2, Dim::angle), "90");
}

}  // namespace
