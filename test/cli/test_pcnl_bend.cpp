// pcnl-bend as a user runs it: one forward solve (table and JSON), the simulation study's table,
// JSON and plots, and the refusals of bad options and configs.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun tool(const std::string& args) { return pcnl::testing::run_tool("pcnl-bend", args); }
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

double json_number(const std::string& json, const std::string& key, std::size_t from = 0) {
  const auto at = json.find("\"" + key + "\":", from);
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

TEST(PcnlBend, HelpNamesBothSubcommands) {
  const ToolRun r = tool("--help");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(has(r.out, "pcnl-bend forward"));
  EXPECT_TRUE(has(r.out, "pcnl-bend study"));
  EXPECT_TRUE(has(r.out, "examples:"));
}

TEST(PcnlBend, ForwardMatchesTheCantileverInAir) {
  // Depth 0: nothing inserted, a pure cantilever: 150 mm, 1 N → PL³/3EI.
  const ToolRun r = tool("forward --tool needle --depth-mm 0 --tip-force-n 1 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const double ei = json_number(r.out, "ei_n_m2");
  EXPECT_NEAR(json_number(r.out, "tip_deflection_m"), 0.15 * 0.15 * 0.15 / (3 * ei), 1e-5);
  const ToolRun t = tool("forward --tool needle --depth-mm 80 --offset-mm 2");
  EXPECT_EQ(t.status, 0);
  EXPECT_TRUE(has(t.out, "entry stretch")) << t.out;
  EXPECT_TRUE(has(t.out, "peak stress")) << t.out;
}

TEST(PcnlBend, StudyTableJsonAndPlots) {
  const std::string dir = ::testing::TempDir() + "/pcnl-bend-cli";
  const ToolRun r = tool("study --tools needle --out " + dir);
  ASSERT_EQ(r.status, 0) << r.out;
  for (const char* w : {"uncompensated", "compensated (plant nominal)", "compensated (plant K -50 %)",
                        "compensated (plant K +50 %)", "curved R250", "straight"}) {
    EXPECT_TRUE(has(r.out, w)) << w << "\n" << r.out;
  }
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0) {
    EXPECT_TRUE(std::ifstream(dir + "/errors.png").good());
    EXPECT_TRUE(std::ifstream(dir + "/shapes.png").good());
  }
  const ToolRun j = tool("study --tools nephroscope --json --no-plot");
  ASSERT_EQ(j.status, 0) << j.out;
  // Runs in order: straight ×4, curved ×4 (uncompensated, nominal, -50 %, +50 %).
  std::size_t at = 0;
  double max[8];
  for (double& m : max) {
    at = j.out.find("{\"tool\"", at + 1);
    m = json_number(j.out, "max_m", at);
  }
  EXPECT_GT(max[4], 1e-3) << "curved, uncompensated: millimetres (the JSON is in metres)";
  EXPECT_LT(max[5], 1e-4) << "curved, compensated";
  EXPECT_GT(max[6], max[5]) << "a mismatched plant degrades it";
}

TEST(PcnlBend, RefusesBadOptionsAndConfigs) {
  const std::string broken = ::testing::TempDir() + "/broken-bending.toml";
  std::ofstream(broken) << "[model]\nelements = 0\n";
  const std::pair<std::string, std::string> cases[] = {
      {"forward --tool laser", "--tool: no tool \"laser\""},
      // Changed with issue 17 point 7: the shared unit parser's wording (value, range, unit).
      {"forward --depth-mm 500", "--depth-mm: '500': expected a value in [0, 150] mm, found 500 mm"},
      {"forward --angle-deg 80", "--angle-deg: '80': expected a value in [-45, 45] deg, found 80 deg"},
      {"forward --depth 0.5m", "--depth: '0.5m': expected a value in [0, 150] mm, found 500 mm"},
      {"forward --angle 5x", "--angle: '5x': expected a number with an optional unit deg|rad"},
      {"forward --offset 2deg", "--offset: '2deg': expected a number with an optional unit mm|m"},
      {"forward --depth 80 --depth-mm 80", "--depth and --depth-mm are the same option"},
      {"study --tools needle,laser --no-plot", "--tool: no tool \"laser\""},
      {"forward --config " + broken,
       "broken-bending.toml:2:12: model.elements: expected a whole number in [1, 160] elements, found 0"},
      {"twist", "unknown subcommand 'twist'"},
  };
  for (const auto& [args, expect] : cases) {
    const ToolRun r = tool(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, expect)) << args << "\n" << r.out;
  }
}

// GIVEN one forward case typed bare (mm, deg), with suffixes, and by the older option names
// WHEN solved THEN the JSON is the same: a bare number is the stated default unit.
TEST(PcnlBend, ForwardTakesBareNumbersSuffixesAndTheOlderNames) {
  EXPECT_TRUE(has(tool("--help").out, "a bare D or O is millimetres, a bare A degrees"));
  const ToolRun bare = tool("forward --tool needle --depth 60 --angle 5 --offset 2 --json");
  const ToolRun suffixed = tool("forward --tool needle --depth 0.06m --angle 0.087266462599716474rad --offset 2mm --json");
  const ToolRun older = tool("forward --tool needle --depth-mm 60 --angle-deg 5deg --offset-mm 0.002m --json");
  ASSERT_EQ(bare.status, 0) << bare.out;
  EXPECT_NEAR(json_number(bare.out, "depth_m"), 0.060, 1e-12) << bare.out;
  EXPECT_EQ(bare.out, suffixed.out);
  EXPECT_EQ(bare.out, older.out);
  const ToolRun text = tool("forward --tool needle --depth 60 --angle 0.087266462599716474rad --offset 2");
  EXPECT_TRUE(has(text.out, "60.0 mm inserted, tilt 5.0°, pivot offset 2.0 mm")) << text.out;
}

// GIVEN the lateral tip force typed bare (N), with the N suffix, and by its older name --tip-force-n
// WHEN solved THEN the same JSON; out of range or in another unit THEN refused naming the option.
TEST(PcnlBend, TheTipForceIsNewtonsBareOrSuffixed) {
  EXPECT_TRUE(has(tool("--help").out, "a bare F newtons")) << "the help states the force's unit";
  const ToolRun bare = tool("forward --tool needle --depth 60 --tip-force 1.5 --json");
  const ToolRun suffixed = tool("forward --tool needle --depth 60 --tip-force 1.5N --json");
  const ToolRun older = tool("forward --tool needle --depth 60 --tip-force-n 1.5 --json");
  ASSERT_EQ(bare.status, 0) << bare.out;
  EXPECT_EQ(bare.out, suffixed.out);
  EXPECT_EQ(bare.out, older.out);
  EXPECT_NE(bare.out, tool("forward --tool needle --depth 60 --json").out) << "the force bends the tool";
  EXPECT_TRUE(has(tool("forward --tool needle --depth 60 --tip-force 1.5").out, "tip force 1.50 N"));
  const std::pair<std::string, std::string> cases[] = {
      {"forward --tip-force 11", "--tip-force: '11': expected a value in [-10, 10] N, found 11 N"},
      {"forward --tip-force-n -20N", "--tip-force-n: '-20N': expected a value in [-10, 10] N, found -20 N"},
      {"forward --tip-force 1mm", "--tip-force: '1mm': expected a number with an optional unit N"},
      {"forward --tip-force 1 --tip-force-n 1", "--tip-force and --tip-force-n are the same option"},
  };
  for (const auto& [args, expect] : cases) {
    const ToolRun r = tool(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, expect)) << args << "\n" << r.out;
  }
}

// GIVEN a forward case typed in mm and deg WHEN solved with --json THEN every figure is SI with
// its unit in the key (issue 17 point 7): 60 mm is depth_m 0.06, 5 deg is angle_rad 0.0873,
// the stress in Pa; no key is in mm, deg, mJ or MPa. The text stays in mm and deg.
TEST(PcnlBend, ForwardJsonIsSiWithTheUnitInEachKey) {
  const ToolRun r = tool("forward --tool needle --depth 60 --angle 5 --offset 2 --tip-force 1 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NEAR(json_number(r.out, "depth_m"), 0.060, 1e-12) << r.out;
  EXPECT_NEAR(json_number(r.out, "angle_rad"), 5 * M_PI / 180, 1e-12) << r.out;
  EXPECT_NEAR(json_number(r.out, "offset_m"), 0.002, 1e-12) << r.out;
  EXPECT_NEAR(json_number(r.out, "tip_force_n"), 1.0, 1e-12) << r.out;
  const double deflection = json_number(r.out, "tip_deflection_m");
  EXPECT_GT(deflection, 1e-5) << "a 1 N tip force bends the needle";
  EXPECT_LT(deflection, 0.02) << "metres, not millimetres";
  EXPECT_GT(json_number(r.out, "yield_pa"), 1e8) << "stainless steel yields at hundreds of MPa, here in Pa";
  EXPECT_GT(json_number(r.out, "peak_stress_pa"), 0.0) << r.out;
  EXPECT_GE(json_number(r.out, "entry_stretch_m"), 0.0) << r.out;
  EXPECT_GE(json_number(r.out, "entry_energy_j"), 0.0) << r.out;
  EXPECT_TRUE(has(r.out, "\"tip_m\":[")) << r.out;
  EXPECT_TRUE(has(r.out, "\"tip_deflection_xy_m\":[")) << r.out;
  for (const char* unit : {"_mm\"", "_deg\"", "_mj\"", "_mpa\"", "_nm2\""})
    EXPECT_FALSE(has(r.out, unit)) << unit << " in " << r.out;
  const ToolRun text = tool("forward --tool needle --depth 60 --angle 5 --offset 2 --tip-force 1");
  EXPECT_TRUE(has(text.out, "60.0 mm inserted, tilt 5.0°, pivot offset 2.0 mm")) << text.out;
}

// GIVEN the study WHEN run with --json THEN each run's errors are in m and its solve times in s.
TEST(PcnlBend, StudyJsonIsSiWithTheUnitInEachKey) {
  const ToolRun j = tool("study --tools needle --json --no-plot");
  ASSERT_EQ(j.status, 0) << j.out;
  for (const char* key : {"\"mean_m\":", "\"rms_m\":", "\"max_m\":", "\"solve_mean_s\":", "\"solve_max_s\":"})
    EXPECT_TRUE(has(j.out, key)) << key << " in " << j.out;
  EXPECT_FALSE(has(j.out, "_mm\"")) << j.out;
  EXPECT_FALSE(has(j.out, "_us")) << j.out;
  const double max = json_number(j.out, "max_m", j.out.find("\"curved R250\""));  // curved, uncompensated
  EXPECT_GT(max, 1e-4) << j.out;
  EXPECT_LT(max, 0.05) << "metres: a needle bends millimetres, not tens of metres";
  const double solve = json_number(j.out, "solve_max_s", j.out.find("\"compensated\":true"));
  EXPECT_GT(solve, 0.0) << j.out;
  EXPECT_LT(solve, 60.0) << "seconds, not microseconds";
}

// The plotting helper every tool uses (tools/common/plot.*), seen through pcnl-bend.
TEST(PcnlBend, WithoutMatplotlibTheStudySaysWhatIsMissingAndHowToInstallIt) {
  // GIVEN a matplotlib that fails to import, first on python's path
  const std::string fake = ::testing::TempDir() + "/pcnl-bend-no-matplotlib";
  std::filesystem::create_directories(fake);
  std::ofstream(fake + "/matplotlib.py") << "raise ImportError('hidden by the test')\n";
  const std::string dir = ::testing::TempDir() + "/pcnl-bend-no-plots";
  std::filesystem::remove_all(dir);
  // WHEN the study runs with its plots
  setenv("PYTHONPATH", fake.c_str(), 1);
  const ToolRun r = tool("study --tools needle --out " + dir);
  unsetenv("PYTHONPATH");
  // THEN the table is there, the missing module is named with the way to install it, and the
  // status says the plots were not drawn
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "compensated (plant nominal)")) << r.out;
  EXPECT_TRUE(has(r.out,
                  "pcnl-bend: no plots: python3 with matplotlib is not installed (make deps, or apt-get install "
                  "python3-matplotlib)"))
      << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir + "/errors.png"));
}

TEST(PcnlBend, PlottingLeavesNoTemporaryFilesBehind) {
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plots not drawn";
  }
  // GIVEN an empty temporary directory for the tool
  const std::string tmp = ::testing::TempDir() + "/pcnl-bend-tmpdir";
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp);
  const std::string out = ::testing::TempDir() + "/pcnl-bend-plots";  // TempDir() reads TMPDIR too
  // WHEN the study draws its plots
  setenv("TMPDIR", tmp.c_str(), 1);
  const ToolRun r = tool("study --tools needle --out " + out);
  unsetenv("TMPDIR");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(out + "/errors.png"));
  // THEN the script's input files and their directory are gone
  EXPECT_TRUE(std::filesystem::is_empty(tmp)) << "left in " << tmp;
}

}  // namespace
