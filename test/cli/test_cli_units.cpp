// The shared parser of typed lengths, angles, velocities and forces (tools/common/cli): a
// number with an optional unit suffix, read into SI, range-checked, every refusal naming the
// option, the text and what was expected. The tools' own tests show it through their options; these pin its edges.
#include <string>
#include <vector>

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

// GIVEN a velocity WHEN parsed THEN a bare number is mm/s (m/s with --m), the suffixes mm/s and
// m/s override it, and a length's suffix is refused (a speed typed as a distance).
TEST(CliUnits, AVelocityIsMillimetresPerSecondUnlessSuffixed) {
  EXPECT_DOUBLE_EQ(parse_quantity("20", Dim::velocity, Unit::mm_s, kWide, "--v"), 0.02);
  EXPECT_DOUBLE_EQ(parse_quantity("0.02", Dim::velocity, Unit::m_s, kWide, "--v"), 0.02);
  EXPECT_DOUBLE_EQ(parse_quantity("20mm/s", Dim::velocity, Unit::m_s, kWide, "--v"), 0.02);
  EXPECT_DOUBLE_EQ(parse_quantity("-0.02m/s", Dim::velocity, Unit::mm_s, kWide, "--v"), -0.02);
  EXPECT_EQ(refusal("20mm", Dim::velocity, Unit::mm_s),
            "--x: '20mm': expected a number with an optional unit mm/s|m/s (a bare number is mm/s)");
  EXPECT_EQ(refusal("3m/s", Dim::velocity, Unit::mm_s, {-2.0, 2.0}),
            "--x: '3m/s': expected a value in [-2000, 2000] mm/s, found 3000 mm/s");
}

// GIVEN a force WHEN parsed THEN newtons, bare or with the suffix N; any other suffix is refused.
TEST(CliUnits, AForceIsNewtons) {
  EXPECT_DOUBLE_EQ(parse_quantity("1.5", Dim::force, Unit::newton, kWide, "--f"), 1.5);
  EXPECT_DOUBLE_EQ(parse_quantity("1.5N", Dim::force, Unit::newton, kWide, "--f"), 1.5);
  for (const char* bad : {"1.5n", "1.5kg", "1.5mm", "N"}) {
    EXPECT_EQ(refusal(bad, Dim::force, Unit::newton),
              std::string("--x: '") + bad + "': expected a number with an optional unit N (a bare number is N)");
  }
  EXPECT_EQ(refusal("20", Dim::force, Unit::newton, {0.0, 10.0}), "--x: '20': expected a value in [0, 10] N, found 20 N");
}

// GIVEN --m WHEN a bare velocity is read THEN it follows the lengths (m/s); a force stays N.
TEST(CliUnits, TheMetreFlagMakesBareVelocitiesMetresPerSecond) {
  char prog[] = "tool", m[] = "--m";
  char* argv[] = {prog, m};
  const pcnl::cli::Args with_m(2, argv, 1, {}, pcnl::cli::kLengthUnitFlags);
  const pcnl::cli::Args without(1, argv, 1, {}, pcnl::cli::kLengthUnitFlags);
  EXPECT_EQ(pcnl::cli::bare_unit(with_m, Dim::velocity), Unit::m_s);
  EXPECT_EQ(pcnl::cli::bare_unit(without, Dim::velocity), Unit::mm_s);
  EXPECT_EQ(pcnl::cli::bare_unit(with_m, Dim::force), Unit::newton);
  EXPECT_EQ(pcnl::cli::bare_unit(with_m, Dim::length), Unit::m);
}

// GIVEN --name and its older name WHEN either is given THEN the same value; both THEN refused.
TEST(CliUnits, AnOlderOptionNameReadsTheSameAndBothAreRefused) {
  char prog[] = "tool", a[] = "--spacing-mm", b[] = "2", c[] = "--spacing", d[] = "2";
  char* older[] = {prog, a, b};
  char* both[] = {prog, a, b, c, d};
  const std::vector<std::string> valued = {"spacing", "spacing-mm"};
  EXPECT_DOUBLE_EQ(pcnl::cli::Args(3, older, 1, valued, {}).quantity_or("spacing", "spacing-mm", Dim::length, 1.0, kWide), 0.002);
  EXPECT_DOUBLE_EQ(pcnl::cli::Args(1, older, 1, valued, {}).quantity_or("spacing", "spacing-mm", Dim::length, 1.0, kWide), 1.0)
      << "neither given: the fallback";
  try {
    pcnl::cli::Args(5, both, 1, valued, {}).quantity_or("spacing", "spacing-mm", Dim::length, 1.0, kWide);
    FAIL() << "accepted both names";
  } catch (const UsageError& e) {
    EXPECT_STREQ(e.what(), "--spacing and --spacing-mm are the same option; give one");
  }
}

// GIVEN SI values WHEN shown to people THEN in mm and deg, round-off below a millionth dropped.
TEST(CliUnits, HumanFiguresAreMillimetresAndDegrees) {
  EXPECT_EQ(pcnl::cli::human(0.238, Dim::length), "238");
  EXPECT_EQ(pcnl::cli::human(5.3e-18, Dim::length), "0");
  EXPECT_EQ(pcnl::cli::human(-1e-18, Dim::length), "0");
  EXPECT_EQ(pcnl::cli::human(kPi / 2, Dim::angle), "90");
  EXPECT_EQ(pcnl::cli::human(0.02, Dim::velocity), "20");
  EXPECT_EQ(pcnl::cli::human(1.5, Dim::force), "1.5");
  EXPECT_STREQ(pcnl::cli::human_unit(Dim::velocity), "mm/s");
  EXPECT_STREQ(pcnl::cli::human_unit(Dim::force), "N");
}

}  // namespace
