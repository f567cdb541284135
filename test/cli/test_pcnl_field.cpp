// pcnl-field as a user runs it: build from demonstration CSVs (with its progress bar and error
// bound), info, probe (exit 1 outside the grid), plot (a PNG, when matplotlib is there), and
// the refusals of bad demonstrations, options and field files.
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

#include "test/support/process.hpp"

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

  // On the path near its start: pulled along it, toward the goal (down in z).
  r = field("probe " + f + " 0.2015 0.001 0.155 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"inside\":true")) << r.out;
  const auto at = r.out.find("\"force_n\":[");
  ASSERT_NE(at, std::string::npos);
  double fx, fy, fz;
  ASSERT_EQ(std::sscanf(r.out.c_str() + at + 11, "%lf,%lf,%lf", &fx, &fy, &fz), 3) << r.out;
  EXPECT_LT(fz, -0.5) << r.out;

  r = field("probe " + f + " 1 1 1");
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
      {"probe " + dir_ + "/expert.field 0.2 0", "expected x y z [vx vy vz]"},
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

}  // namespace
