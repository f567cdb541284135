// pcnld --route-out as programs and people read it (issue 17 point 7): the prepared route as
// CSV in SI with the unit in every column's name, and pcnl-log report's plots reading it and
// the tick CSV by those names, with the limits of the safety config they are given.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

std::vector<double> numbers(const std::string& line) {
  std::vector<double> v;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, ',');) v.push_back(std::strtod(cell.c_str(), nullptr));
  return v;
}

class RouteCsv : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const pcnl::testing::PlanFixture& p = pcnl::testing::small_plan("pcnld-route-csv");
    dir_ = new std::string(p.dir);
    path_ = new std::string(p.path);
    // A short run on virtual time: the route is written before the devices come up.
    run_ = new ToolRun(run_tool("pcnld", "--config config/sim.toml --virtual-time --path " + p.path + " --socket '' --log " +
                                             p.dir + "/route-run.log --route-out " + p.dir + "/route.csv --duration 0.5"));
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete path_;
    delete run_;
  }
  static std::string* dir_;
  static std::string* path_;
  static ToolRun* run_;
};
std::string* RouteCsv::dir_ = nullptr;
std::string* RouteCsv::path_ = nullptr;
ToolRun* RouteCsv::run_ = nullptr;

// GIVEN a planned phantom path WHEN pcnld prepares its route with --route-out THEN the header
// names every figure's unit and the values are SI: metres along and across the phantom, the tilt
// in radians.
TEST_F(RouteCsv, TheColumnsNameTheirUnitsAndHoldSiValues) {
  ASSERT_EQ(run_->status, 0) << run_->out;
  std::ifstream in(*dir_ + "/route.csv");
  std::string head, line;
  ASSERT_TRUE(std::getline(in, head));
  EXPECT_EQ(head,
            "s_m,tip_x_m,tip_y_m,tip_z_m,ik_tip_x_m,ik_tip_y_m,ik_tip_z_m,shaft_x_m,shaft_y_m,shaft_z_m,tilt_rad,"
            "deflection_m,inside");
  int rows = 0;
  double last_s = -1;
  while (std::getline(in, line)) {
    const std::vector<double> v = numbers(line);
    ASSERT_EQ(v.size(), 13u) << line;
    EXPECT_GE(v[0], last_s) << "s_m grows along the route: " << line;
    last_s = v[0];
    for (int i = 1; i < 10; ++i) EXPECT_LT(std::abs(v[i]), 1.0) << "metres in the arm's reach: " << line;
    EXPECT_GE(v[10], 0.0) << line;
    EXPECT_LT(v[10], M_PI / 2) << "radians, within a right angle of the entry axis: " << line;
    EXPECT_LT(v[11], 0.05) << "deflection in metres: " << line;
    EXPECT_TRUE(v[12] == 0 || v[12] == 1) << line;
    ++rows;
  }
  EXPECT_GT(rows, 10) << "a point every millimetre of a path tens of mm long";
  EXPECT_GT(last_s, 0.01) << "the route is tens of mm, in metres";
  EXPECT_LT(last_s, 0.5) << "the route is tens of mm, in metres";
}

// GIVEN that route and the run's log WHEN pcnl-log report draws the run THEN its plot script
// reads both CSVs by their unit names and writes the PNGs.
TEST_F(RouteCsv, TheReportsPlotsReadTheRouteAndTheTicksByTheirUnitNames) {
  ASSERT_EQ(run_->status, 0) << run_->out;
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plots not drawn";
  }
  const std::string plots = *dir_ + "/route-plots";
  std::filesystem::remove_all(plots);
  const ToolRun r =
      run_tool("pcnl-log", "report " + *dir_ + "/route-run.log --path " + *path_ +
                               " --scenario config/scenarios/phantom.toml --route " + *dir_ + "/route.csv --plot " + plots);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_FALSE(has(r.out, "KeyError")) << r.out;
  for (const char* png : {"tip_path.png", "forces.png", "rcm.png", "timeline.png"}) {
    EXPECT_TRUE(std::filesystem::exists(plots + "/" + png)) << png << "\n" << r.out;
  }
}

// GIVEN a safety config whose RCM and force limits are not the shipped ones WHEN pcnl-log report
// draws the run with it THEN the limit lines are those values (said on stdout), the device clamp
// that of the field.toml beside it, not constants of the script, and the tip plot carries the scenario's anatomy.
TEST_F(RouteCsv, TheReportsPlotsDrawTheLimitsOfTheSafetyConfigTheyAreGiven) {
  ASSERT_EQ(run_->status, 0) << run_->out;
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plots not drawn";
  }
  std::ifstream in("config/safety.toml");
  std::stringstream text;
  text << in.rdbuf();
  std::string safety = text.str();
  for (const auto& [from, to] : {std::pair<std::string, std::string>{"max_deviation_mm = 2.0", "max_deviation_mm = 1.25"},
                                 {"guidance_max_n = 3.0", "guidance_max_n = 2.5"}}) {
    const auto at = safety.find(from);
    ASSERT_NE(at, std::string::npos) << from << " is not in config/safety.toml";
    safety.replace(at, from.size(), to);
  }
  const std::string file = *dir_ + "/safety-limits.toml";
  std::ofstream(file) << safety;
  // and the Falcon's own clamp in field.toml beside it
  std::ifstream fin("config/field.toml");
  std::stringstream ftext;
  ftext << fin.rdbuf();
  std::string field = ftext.str();
  const auto clamp = field.find("max_force_n = 8.0");
  ASSERT_NE(clamp, std::string::npos) << "max_force_n = 8.0 is not in config/field.toml";
  field.replace(clamp, 17, "max_force_n = 6.5");
  std::ofstream(*dir_ + "/field.toml") << field;
  const std::string plots = *dir_ + "/limit-plots";
  std::filesystem::remove_all(plots);
  const ToolRun r = run_tool("pcnl-log", "report " + *dir_ + "/route-run.log --path " + *path_ +
                                             " --scenario config/scenarios/phantom.toml --route " + *dir_ + "/route.csv --plot " +
                                             plots + " --safety " + file);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "RCM deviation 1.25 mm (rcm.max_deviation_mm)")) << r.out;
  EXPECT_TRUE(has(r.out, "force clamp 2.5 N (force.guidance_max_n)")) << r.out;
  EXPECT_TRUE(has(r.out, "device clamp 6.5 N (" + *dir_ + "/field.toml render.max_force_n)")) << r.out;
  EXPECT_TRUE(has(r.out, "anatomy of config/scenarios/phantom.toml: 10 structures")) << r.out;
  for (const char* png : {"tip_path.png", "forces.png", "rcm.png", "timeline.png"}) {
    EXPECT_TRUE(std::filesystem::exists(plots + "/" + png)) << png << "\n" << r.out;
  }
}

// GIVEN a safety config that cannot be read WHEN pcnl-log report draws the run THEN the plots are
// drawn without limit lines and the script says why.
TEST_F(RouteCsv, TheReportsPlotsWithoutASafetyConfigSayTheyHaveNoLimitLines) {
  ASSERT_EQ(run_->status, 0) << run_->out;
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") != 0) {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plots not drawn";
  }
  const std::string plots = *dir_ + "/no-limit-plots";
  std::filesystem::remove_all(plots);
  const ToolRun r = run_tool("pcnl-log", "report " + *dir_ + "/route-run.log --route " + *dir_ + "/route.csv --plot " + plots +
                                             " --safety " + *dir_ + "/no-such-safety.toml");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "no-such-safety.toml")) << r.out;
  EXPECT_TRUE(has(r.out, "no limit lines")) << r.out;
  EXPECT_TRUE(std::filesystem::exists(plots + "/rcm.png")) << r.out;
}

}  // namespace
