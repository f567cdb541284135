// pcnl-field as a user runs it: build from demonstration CSVs (with its progress bar and error
// bound), info, probe (exit 1 outside the grid), plot (a PNG, when matplotlib is there), and
// the refusals of bad demonstrations, options and field files; lengths, velocities and forces
// typed and read in mm, mm/s and N (unit suffixes accepted), JSON in SI.
#include <sys/wait.h>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "src/field/field_config.hpp"
#include "test/support/process.hpp"
#include "tools/common/cli.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun field(const std::string& args) { return pcnl::testing::run_tool("pcnl-field", args); }

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class PcnlField : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/pcnl-field-cli";
    std::filesystem::create_directories(dir_);
    std::ofstream d(dir_ + "/expert.csv");
    d << "t_s,x_m,y_m,z_m\n";
    for (int i = 0; i <= 600; ++i) {  // 70 mm down, with a bend
      const double s = i / 600.0;
      d << s * 30 << ',' << 0.2 + 0.01 * std::sin(3 * s) << ',' << 0.02 * s << ',' << 0.16 - 0.07 * s << '\n';
    }
    d.close();
    build_ = field("build --demos " + dir_ + "/expert.csv --out " + dir_ + "/expert.field --resolution 48");
  }
  static std::string dir_;
  static ToolRun build_;
};
std::string PcnlField::dir_;
ToolRun PcnlField::build_;

TEST_F(PcnlField, HelpExitsZeroAndShowsEverySubcommand) {
  const ToolRun r = field("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* s : {"pcnl-field build", "pcnl-field info", "pcnl-field probe", "pcnl-field plot", "t_s,x_m,y_m,z_m"}) {
    EXPECT_TRUE(has(r.out, s)) << s;
  }
}

TEST_F(PcnlField, BuildInfoProbeAndPlot) {
  const std::string f = dir_ + "/expert.field";
  ToolRun r = build_;
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "building [")) << "no progress bar: " << r.out;
  EXPECT_TRUE(has(r.out, "cut-off error bound")) << r.out;

  r = field("info " + f + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* k : {"\"dims\":[", "\"kernel_points\":", "\"demo_hash\":", "\"push_n\":1"}) EXPECT_TRUE(has(r.out, k)) << k;

  // On the path near its start: pulled along it, toward the goal (down in z). (Was typed in
  // metres, 0.2015 0.001 0.155: bare numbers are millimetres since issue 17.)
  r = field("probe " + f + " 201.5 1 155 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"inside\":true")) << r.out;
  const auto at = r.out.find("\"force_n\":[");
  ASSERT_NE(at, std::string::npos);
  double fx, fy, fz;
  ASSERT_EQ(std::sscanf(r.out.c_str() + at + 11, "%lf,%lf,%lf", &fx, &fy, &fz), 3) << r.out;
  EXPECT_LT(fz, -0.5) << r.out;

  r = field("probe " + f + " 1000 1000 1000");
  EXPECT_EQ(r.status, 1) << "outside the grid";
  EXPECT_TRUE(has(r.out, "outside the grid")) << r.out;

  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plot not tested";
  }
  const std::string png = dir_ + "/slice.png";
  r = field("plot " + f + " --out " + png + " --axis x --demos " + dir_ + "/expert.csv");
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(png, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_TRUE(has(r.out, "clipped at the device clamp 8 N (render.max_force_n)")) << r.out;
}

// GIVEN a field config whose device clamp is 5 N WHEN the slice is plotted with it THEN its
// colour scale stops at 5 N, the config's value, not the grid's largest force.
TEST_F(PcnlField, ThePlotsColourScaleStopsAtTheConfigsDeviceClamp) {
  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plot not tested";
  }
  ASSERT_EQ(build_.status, 0) << build_.out;
  std::ifstream in("config/field.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string cfg = text.str();
  const std::string from = "max_force_n = 8.0";
  const auto at = cfg.find(from);
  ASSERT_NE(at, std::string::npos) << from << " is not in config/field.toml";
  cfg.replace(at, from.size(), "max_force_n = 5.0");
  const std::string file = dir_ + "/clamp5.toml";
  std::ofstream(file) << cfg;
  const ToolRun r = field("plot " + dir_ + "/expert.field --out " + dir_ + "/clamp5.png --config " + file);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "clipped at the device clamp 5 N (render.max_force_n)")) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/clamp5.png")) << r.out;
}

TEST_F(PcnlField, BadInputIsRefusedWithExitTwoAndAReason) {
  std::ofstream(dir_ + "/bad.csv") << "t_s,x_m,y_m,z_m\n0,0.1,0,0\n0.1,0.1,oops,0\n";
  std::ofstream(dir_ + "/junk.field") << "not a field";
  struct Bad {
    std::string args, expect;
  };
  const Bad cases[] = {
      {"build --demos " + dir_ + "/bad.csv --out " + dir_ + "/x.field", "bad.csv:3:9: y_m: expected a finite number"},
      {"build --demos " + dir_ + "/expert.csv", "--out FILE is required"},
      {"build --demos " + dir_ + "/expert.csv --out " + dir_ + "/x.field --resolution 1", "--resolution: expected an integer"},
      {"build --demos " + dir_ + "/expert.csv --out " + dir_ + "/x.field --box 0,0,0,1,1", "--box"},
      {"info " + dir_ + "/junk.field", "junk.field: not a pcnl field file"},
      {"info /nonexistent.field", "/nonexistent.field: cannot open"},
      {"probe " + dir_ + "/expert.field 200 0", "expected X Y Z [VX VY VZ]"},
      {"plot " + dir_ + "/expert.field --out " + dir_ + "/p.png --axis w", "--axis: expected x, y or z"},
      {"frobnicate", "unknown subcommand 'frobnicate'"},
  };
  for (const Bad& b : cases) {
    const ToolRun r = field(b.args);
    EXPECT_EQ(r.status, 2) << b.args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, b.expect)) << b.args << "\n" << r.out;
  }
}

TEST_F(PcnlField, AnOutlierRowIsRefusedAtOnceNamingItsLineAndColumn) {
  // GIVEN the expert's file with one outlier row (was: pcnl-field build grew past 1 GiB)
  std::ifstream in(dir_ + "/expert.csv");
  std::ofstream out(dir_ + "/outlier.csv");
  std::string row;
  for (int line = 1; std::getline(in, row); ++line)  // line 300 is the sample at t = 14.9 s
    out << (line == 300 ? "14.9,1e6,0,0.1" : row) << '\n';
  out.close();
  const ToolRun r = field("build --demos " + dir_ + "/outlier.csv --out " + dir_ + "/outlier.field");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "outlier.csv:300:6: x_m: expected a position in the workspace [-500 mm, 500 mm]")) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/outlier.field"));
}

TEST_F(PcnlField, ADemonstrationInMillimetresIsRefusedSayingSo) {
  // GIVEN the expert's path written in millimetres under the metre header (was: a field with
  // 646 mm spacing and 14 kN forces, exit 0)
  std::ofstream d(dir_ + "/mm.csv");
  d << "t_s,x_m,y_m,z_m\n";
  for (int i = 0; i <= 600; ++i) {
    const double s = i / 600.0;
    d << s * 30 << ',' << 200 + 10 * std::sin(3 * s) << ',' << 20 * s << ',' << 160 - 70 * s << '\n';
  }
  d.close();
  const ToolRun r = field("build --demos " + dir_ + "/mm.csv --out " + dir_ + "/mm.field");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "mm.csv:2:3: x_m: expected a position in the workspace")) << r.out;
  EXPECT_TRUE(has(r.out, "looks like millimetres")) << r.out;
}

TEST_F(PcnlField, TheMemoryBudgetIsSharedByTheDemonstrationsAndCountedAtTheBuildsSpacing) {
  // GIVEN a config with a budget of 1000 points; the expert's 70 mm path at 0.1 mm is ~700
  std::ifstream in("config/field.toml");  // tests run from the repository root
  std::stringstream text;
  text << in.rdbuf();
  std::string t = text.str();
  t.replace(t.find("max_points       = 1000000"), 26, "max_points       = 1000");
  std::ofstream(dir_ + "/small.toml") << t;
  const std::string demos = " --demos " + dir_ + "/expert.csv," + dir_ + "/expert.csv --out " + dir_ + "/budget.field";
  // WHEN built at 1 mm THEN both fit; at 0.1 mm THEN the second file is refused
  ToolRun r = field("build --config " + dir_ + "/small.toml --resolution 16" + demos);
  EXPECT_EQ(r.status, 0) << r.out;
  r = field("build --config " + dir_ + "/small.toml --resolution 16 --spacing-mm 0.1" + demos);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "expert.csv:")) << r.out;
  EXPECT_TRUE(has(r.out, "resampled points (demonstrations.max_points, the memory budget)")) << r.out;
}

// --- units: people type and read mm, mm/s and N; JSON stays SI -------------------------------

/// The JSON text after `key` up to the closing bracket or the next comma at depth 0.
std::string json_value(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return "(no " + key + ")";
  const auto from = at + key.size() + 3;
  const auto to = json[from] == '[' ? json.find(']', from) + 1 : json.find_first_of(",}", from);
  return json.substr(from, to - from);
}

// GIVEN the help WHEN read THEN it states the units of bare numbers, the suffixes, and every
// default with its unit as the shipped config/field.toml sets it.
TEST_F(PcnlField, HelpStatesTheUnitsAndTheDefaults) {
  const ToolRun r = field("--help");
  ASSERT_EQ(r.status, 0);
  for (const char* s : {"a bare number is mm, mm/s", "or N", "200mm, 0.2m, 10mm/s, 0.01m/s, 1.5N", "--m ", "within +-1000 mm",
                        "within +-2000 mm/s", "0 to 10 N", "0.05 to 20 mm", "info --json and probe --json are SI"}) {
    EXPECT_TRUE(has(r.out, s)) << s;
  }
  const pcnl::field::FieldConfig cfg = pcnl::field::load_field_config("config/field.toml");
  using pcnl::cli::Dim;
  using pcnl::cli::human;
  EXPECT_TRUE(has(r.out, "field.push_n [" + human(cfg.params.push, Dim::force) + " N]")) << r.out;
  EXPECT_TRUE(has(r.out, "field.resample_spacing_mm [" + human(cfg.params.resample_spacing, Dim::length) + " mm]")) << r.out;
  EXPECT_TRUE(has(r.out, "grid.margin_mm [" + human(cfg.margin, Dim::length) + " mm]")) << r.out;
  EXPECT_TRUE(has(r.out, "grid.resolution [" + std::to_string(cfg.resolution) + "]")) << r.out;
  EXPECT_TRUE(has(r.out, "render.max_force_n [" + human(cfg.max_force, Dim::force) + " N]")) << r.out;
}

// GIVEN a point and a velocity typed as bare numbers WHEN probed THEN they are mm and mm/s: the
// same force as the same point typed in metres with suffixes, or under --m; JSON echoes SI.
TEST_F(PcnlField, ProbeReadsBareNumbersAsMillimetresAndMillimetresPerSecond) {
  ASSERT_EQ(build_.status, 0) << build_.out;
  const std::string f = dir_ + "/expert.field";
  const ToolRun mm = field("probe " + f + " 201.5 1 155 0 0 -10 --json");
  const ToolRun suffixed = field("probe " + f + " 0.2015m 1mm 155mm 0mm/s 0 -0.01m/s --json");
  const ToolRun metres = field("probe " + f + " 0.2015 0.001 0.155 0 0 -0.01 --json --m");
  ASSERT_EQ(mm.status, 0) << mm.out;
  EXPECT_EQ(json_value(mm.out, "position_m"), "[0.2015,0.001,0.155]") << mm.out;
  EXPECT_EQ(json_value(mm.out, "velocity_m_s"), "[0,0,-0.01]") << mm.out;
  EXPECT_EQ(json_value(suffixed.out, "force_n"), json_value(mm.out, "force_n")) << suffixed.out;
  EXPECT_EQ(json_value(metres.out, "force_n"), json_value(mm.out, "force_n")) << metres.out;
  // and a velocity damps: the same point at rest feels another force
  EXPECT_NE(json_value(field("probe " + f + " 201.5 1 155 --json").out, "force_n"), json_value(mm.out, "force_n"));
}

// GIVEN a probe WHEN printed for people THEN the point in mm, the velocity in mm/s, the force in N.
TEST_F(PcnlField, ProbeAndInfoPrintMillimetres) {
  ASSERT_EQ(build_.status, 0) << build_.out;
  const std::string f = dir_ + "/expert.field";
  ToolRun r = field("probe " + f + " 0.2015m 1 155 0 0 -10");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "at [mm]      201.5, 1, 155, velocity [mm/s] 0, 0, -10")) << r.out;
  EXPECT_TRUE(has(r.out, "force [N]")) << r.out;
  r = field("info " + f);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "box [mm]    (")) << r.out;
  EXPECT_TRUE(has(build_.out, " mm, cut-off build")) << "the build summary's box in mm: " << build_.out;
}

// GIVEN a point typed in metres without --m WHEN probed THEN outside the grid, and the tool says
// why it may be.
TEST_F(PcnlField, APointTypedInMetresWithoutAUnitIsOutsideAndSaysSo) {
  const ToolRun r = field("probe " + dir_ + "/expert.field 0.2015 0.001 0.155");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "metres typed without --m or a unit?")) << r.out;
}

// GIVEN --box, --spacing, --push and --at with bare numbers, suffixes or older names WHEN built or
// plotted THEN read as mm and N: the field's SI JSON shows the values.
TEST_F(PcnlField, BuildOptionsAreMillimetresAndNewtons) {
  const std::string out = dir_ + "/units.field";
  ToolRun r = field("build --demos " + dir_ + "/expert.csv --out " + out +
                    " --resolution 16 --box 150,-50,50,0.25m,50mm,200 --spacing 2 --push 0.5N");
  ASSERT_EQ(r.status, 0) << r.out;
  r = field("info " + out + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_EQ(json_value(r.out, "origin_m"), "[0.15,-0.05,0.05]") << r.out;
  EXPECT_EQ(json_value(r.out, "resample_spacing_m"), "0.002") << r.out;
  EXPECT_EQ(json_value(r.out, "push_n"), "0.5") << r.out;
  r = field("build --demos " + dir_ + "/expert.csv --out " + out + " --resolution 16 --spacing-mm 0.002m --push-n 2");
  ASSERT_EQ(r.status, 0) << "the older names still work: " << r.out;
  r = field("info " + out + " --json");
  EXPECT_EQ(json_value(r.out, "resample_spacing_m"), "0.002") << r.out;
  EXPECT_EQ(json_value(r.out, "push_n"), "2") << r.out;
}

// GIVEN a bad unit or an out-of-range value WHEN given to any option or probe value THEN exit 2,
// the refusal naming the option, the text, what was expected (in the human unit) and what was
// found; nothing is written.
TEST_F(PcnlField, ABadUnitOrAnOutOfRangeValueIsRefusedNamingTheOption) {
  const std::string demos = "build --demos " + dir_ + "/expert.csv --out " + dir_ + "/refused.field ";
  const std::string f = dir_ + "/expert.field";
  struct Bad {
    std::string args, expect;
  };
  const Bad cases[] = {
      {demos + "--push 1kg", "--push: '1kg': expected a number with an optional unit N (a bare number is N)"},
      {demos + "--spacing 1deg", "--spacing: '1deg': expected a number with an optional unit mm|m (a bare number is mm)"},
      {demos + "--box 0,0,0,1ft,1,1", "--box: '1ft': expected a number with an optional unit mm|m"},
      {"probe " + f + " 200 0 100 0 0 -10mm", "probe VZ: '-10mm': expected a number with an optional unit mm/s|m/s"},
      {demos + "--push 20", "--push: '20': expected a value in [0, 10] N, found 20 N"},
      {demos + "--push-n 11N", "--push-n: '11N': expected a value in [0, 10] N, found 11 N"},
      {demos + "--spacing 0.1m", "--spacing: '0.1m': expected a value in [0.05, 20] mm, found 100 mm"},
      {demos + "--spacing-mm 0.01", "--spacing-mm: '0.01': expected a value in [0.05, 20] mm, found 0.01 mm"},
      {demos + "--box 0,0,0,2m,1,1", "--box: '2m': expected a value in [-1000, 1000] mm, found 2000 mm"},
      {demos + "--box 0.15,-0.05,0.05,0.25,0.05,0.2",
       "--box: (0.15, -0.05, 0.05) .. (0.25, 0.05, 0.2) mm holds no demonstration"},
      {demos + "--box 0.15,-0.05,0.05,0.25,0.05,0.2", "holds no demonstration sample (bare numbers are mm)"},
      {demos + "--spacing 1 --spacing-mm 1", "--spacing and --spacing-mm are the same option; give one"},
      {demos + "--m --mm", "--mm and --m contradict each other"},
      {demos + "--threads 1.5", "--threads: expected an integer from 0 to 256, found 1.5"},
      {"probe " + f + " 2m 0 100", "probe X: '2m': expected a value in [-1000, 1000] mm, found 2000 mm"},
      {"probe " + f + " 200 0 100 0 0 3m/s", "probe VZ: '3m/s': expected a value in [-2000, 2000] mm/s, found 3000 mm/s"},
      {"plot " + f + " --out " + dir_ + "/p.png --at 0.5", "--at: 0.5 mm is outside the grid along z"},
      {"plot " + f + " --out " + dir_ + "/p.png --at 5m", "--at: '5m': expected a value in [-1000, 1000] mm, found 5000 mm"},
      {"plot " + f + " --out " + dir_ + "/p.png --stride 0", "--stride: expected an integer from 1 to 1000, found 0"},
  };
  for (const Bad& b : cases) {
    const ToolRun r = field(b.args);
    EXPECT_EQ(r.status, 2) << b.args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, b.expect)) << b.args << "\n" << r.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir_ + "/refused.field"));
}

}  // namespace
