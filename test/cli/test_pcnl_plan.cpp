// pcnl-plan as a user runs it: plan a scenario (progress, table, Pareto and path files, plots),
// show a path against its scenario and have it refused against another, choose another
// candidate from the Pareto file (and have a tampered one refused), check scenarios,
// the NSGA-II benchmark's JSON, and the refusals of bad options and files.
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ToolRun;

ToolRun tool(const std::string& args) { return pcnl::testing::run_tool("pcnl-plan", args); }
bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
bool exists(const std::string& f) { return std::ifstream(f).good(); }

double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

const std::string kPhantom = "config/scenarios/phantom.toml", kPatient = "config/scenarios/patient.toml";

class PcnlPlan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = ::testing::TempDir() + "/pcnl-plan-cli";
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    run_ = tool("plan " + kPhantom + " --pop 60 --generations 40 --out " + dir_ + "/phantom");
  }
  static std::string dir_;
  static ToolRun run_;
};
std::string PcnlPlan::dir_;
ToolRun PcnlPlan::run_;

TEST_F(PcnlPlan, HelpListsEverySubcommandAndPickMode) {
  const ToolRun r = tool("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* w : {"plan SCENARIO", "check SCENARIO", "show PATH", "choose PARETO", "--index N", "benchmark --problem",
                        "knee", "weights w1,w2,w3,w4", "safest", "shortest", "index N", "examples:"}) {
    EXPECT_TRUE(has(r.out, w)) << w;
  }
}

TEST_F(PcnlPlan, PlansThePhantomWithATableFilesAndPlots) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  EXPECT_TRUE(has(run_.out, "planning 100 %  generation 40/40")) << "the progress, as lines in a log";
  EXPECT_TRUE(has(run_.out, "closest")) << "the candidates' table";
  EXPECT_TRUE(has(run_.out, "(rod)")) << "the closest structure is named";
  EXPECT_TRUE(has(run_.out, "chosen: #")) << run_.out;
  EXPECT_TRUE(has(run_.out, "by knee"));
  for (const char* f : {"/phantom/pareto.toml", "/phantom/path.toml"}) EXPECT_TRUE(exists(dir_ + f)) << f;
  if (std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0) {
    EXPECT_TRUE(exists(dir_ + "/phantom/anatomy.png"));
    EXPECT_TRUE(exists(dir_ + "/phantom/front.png"));
  } else {
    GTEST_SKIP() << "python3-matplotlib is not installed (make deps installs it): plots not checked";
  }
}

TEST_F(PcnlPlan, ShowsAPathAgainstItsScenarioAndRefusesItAgainstAnother) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  const ToolRun ok = tool("show " + dir_ + "/phantom/path.toml --scenario " + kPhantom);
  EXPECT_EQ(ok.status, 0) << ok.out;
  EXPECT_TRUE(has(ok.out, "opening centre to lower pole stone")) << ok.out;
  EXPECT_TRUE(has(ok.out, "P0 = (200.0, 0.0, 140.0) mm")) << ok.out;
  EXPECT_TRUE(has(ok.out, "re-checked against " + kPhantom + ": every figure recomputed")) << ok.out;
  const ToolRun bad = tool("show " + dir_ + "/phantom/path.toml --scenario " + kPatient);
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "scenario_hash: this path was planned for scenario \"phantom\"")) << bad.out;
  EXPECT_TRUE(has(bad.out, "refusing a path planned for another anatomy")) << bad.out;
}

TEST_F(PcnlPlan, GivenAControlPointMovedTowardTheRodWhenShownThenTheFileIsRefusedWithStoredAndRecomputed) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  const std::string moved = pcnl::testing::moved_toward_rod(dir_ + "/phantom/path.toml", dir_ + "/path-moved.toml");
  const ToolRun r = tool("show " + moved + " --scenario " + kPhantom);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "path-moved.toml:")) << r.out;
  EXPECT_TRUE(has(r.out, "closest_approach_mm: stored ")) << r.out;
  EXPECT_TRUE(has(r.out, ", recomputed ")) << r.out;
  EXPECT_TRUE(has(r.out, "violates \"clearance\"")) << r.out;
  EXPECT_FALSE(has(r.out, "P0 = ")) << "nothing of the refused path is shown";
}

TEST_F(PcnlPlan, GivenAbsurdStoredFiguresWhenShownThenTheFileIsRefusedNamingTheFigure) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  const std::string src = dir_ + "/phantom/path.toml";
  ToolRun r = tool("show " + pcnl::testing::with_value(src, "closest_approach_mm", "1e308", dir_ + "/path-huge.toml") +
                   " --scenario " + kPhantom);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "closest_approach_mm: expected a value in [-3500, 3500] mm, found 1e+308")) << r.out;
  r = tool("show " + pcnl::testing::with_value(src, "length_mm", "-1", dir_ + "/path-neg.toml") + " --scenario " + kPhantom);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "length_mm: expected a value in [0, 21000] mm, found -1")) << r.out;
}

std::string read_file(const std::string& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST_F(PcnlPlan, ChooseListsEveryCandidateOfTheParetoFileReChecked) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  const ToolRun r = tool("choose " + dir_ + "/phantom/pareto.toml --scenario " + kPhantom);
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "candidates, opening centre to lower pole stone in \"phantom\"")) << r.out;
  EXPECT_TRUE(has(r.out, "every candidate's figures recomputed agree, every constraint holds")) << r.out;
  EXPECT_TRUE(has(r.out, "safest")) << r.out;
  EXPECT_TRUE(has(r.out, "shortest")) << r.out;
  EXPECT_FALSE(has(r.out, "candidates shown")) << "every row, not a sample";
  EXPECT_TRUE(has(r.out, "--index N")) << "how to write another";
  EXPECT_EQ(read_file(dir_ + "/phantom/path.toml").find("pick = \"index"), std::string::npos) << "nothing written";
}

TEST_F(PcnlPlan, ChooseWritesCandidateNsPathFileAsPlanWouldAndPcnldLoadsIt) {
  // GIVEN a plan's pareto.toml and the same plan run again with --pick index 1
  ASSERT_EQ(run_.status, 0) << run_.out;
  const ToolRun planned =
      tool("plan " + kPhantom + " --pop 60 --generations 40 --no-plot --pick index 1 --out " + dir_ + "/phantom-index1");
  ASSERT_EQ(planned.status, 0) << planned.out;
  // WHEN candidate 1 is chosen from the Pareto file, without re-planning
  const ToolRun r =
      tool("choose " + dir_ + "/phantom/pareto.toml --scenario " + kPhantom + " --index 1 --out " + dir_ + "/phantom-chosen");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "chosen: #1 by index")) << r.out;
  // THEN its path.toml is the one plan wrote for that candidate, and it loads in show and pcnld
  const std::string chosen = dir_ + "/phantom-chosen/path.toml";
  EXPECT_EQ(read_file(chosen), read_file(dir_ + "/phantom-index1/path.toml"));
  const ToolRun show = tool("show " + chosen + " --scenario " + kPhantom);
  EXPECT_EQ(show.status, 0) << show.out;
  EXPECT_TRUE(has(show.out, "picked by index 1 (candidate 1)")) << show.out;
  const ToolRun d =
      pcnl::testing::run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --duration 0.1 --path " + chosen);
  EXPECT_EQ(d.status, 0) << d.out;
}

TEST_F(PcnlPlan, GivenATamperedCandidateWhenChosenThenTheParetoFileIsRefusedAndNothingIsWritten) {
  ASSERT_EQ(run_.status, 0) << run_.out;
  std::string t = read_file(dir_ + "/phantom/pareto.toml");
  const auto at = t.find("\nlength_mm = ", t.find("\nindex = 2\n")) + 1;
  t = t.substr(0, at) + "length_mm = 1.2345" + t.substr(t.find('\n', at));
  const std::string f = dir_ + "/tampered/pareto.toml";
  std::filesystem::create_directories(dir_ + "/tampered");
  std::ofstream(f) << t;
  const ToolRun r = tool("choose " + f + " --scenario " + kPhantom + " --index 0");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "tampered/pareto.toml:")) << r.out;
  EXPECT_TRUE(has(r.out, "candidate 2: stored 1.2345, recomputed ")) << r.out;
  EXPECT_FALSE(exists(dir_ + "/tampered/path.toml"));
}

TEST_F(PcnlPlan, PicksByWeightsIndexAndExtremesWithAJsonSummary) {
  const std::string base = "plan " + kPatient + " --pop 40 --generations 30 --no-plot --json --out " + dir_ + "/patient";
  const ToolRun w = tool(base + " --pick weights 0,1,0,0");
  ASSERT_EQ(w.status, 0) << w.out;
  EXPECT_TRUE(has(w.out, "\"pick\":\"weights 0,1,0,0\"")) << w.out;
  EXPECT_TRUE(has(w.out, "\"target\":\"upper pole stone\""));
  EXPECT_GT(json_number(w.out, "candidates"), 1);
  EXPECT_GT(json_number(w.out, "closest_approach_m"), 5e-3) << "bone margin 5 mm, in SI";
  EXPECT_LT(json_number(w.out, "closest_approach_m"), 0.2) << "metres, not millimetres";
  EXPECT_GT(json_number(w.out, "length_m"), 0.02) << w.out;
  EXPECT_LT(json_number(w.out, "length_m"), 0.5) << "metres, not millimetres: " << w.out;
  for (const char* human : {"_mm\"", "_mj\"", "_deg\""})
    EXPECT_FALSE(has(w.out, human)) << "JSON is SI: " << human << " in " << w.out;
  const ToolRun safest = tool(base + " --pick safest");
  const ToolRun shortest = tool(base + " --pick shortest");
  ASSERT_EQ(safest.status, 0);
  ASSERT_EQ(shortest.status, 0);
  EXPECT_GE(json_number(safest.out, "closest_approach_m"), json_number(shortest.out, "closest_approach_m"));
  EXPECT_LE(json_number(shortest.out, "length_m"), json_number(safest.out, "length_m"));
  const ToolRun idx = tool(base + " --pick index 0");
  EXPECT_EQ(idx.status, 0);
  EXPECT_EQ(json_number(idx.out, "chosen"), 0);
  const ToolRun far = tool(base + " --pick index 100000");
  EXPECT_EQ(far.status, 2);
  EXPECT_TRUE(has(far.out, "--pick: index 100000: expected 0 to")) << far.out;
}

TEST_F(PcnlPlan, ChecksAScenarioAndItsReach) {
  const ToolRun r = tool("check " + kPatient);
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "rib 12")) << r.out;
  EXPECT_TRUE(has(r.out, "hull")) << r.out;
  EXPECT_TRUE(has(r.out, "reachable"));
  EXPECT_FALSE(has(r.out, "NOT reachable"));
}

TEST_F(PcnlPlan, BenchmarkPrintsTheFrontAndTheTime) {
  const ToolRun r = tool("benchmark --problem zdt1 --pop 100 --generations 250 --seed 1 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "\"front\":[[")) << r.out.substr(0, 300);
  EXPECT_GT(json_number(r.out, "duration_s"), 0.0);
  EXPECT_GE(json_number(r.out, "hypervolume"), 0.99 * 0.6614);
  EXPECT_EQ(json_number(r.out, "evaluations"), 100 * 251);
  const ToolRun bad = tool("benchmark --problem zdt5");
  EXPECT_EQ(bad.status, 2);
  EXPECT_TRUE(has(bad.out, "--problem: expected zdt1, zdt2, zdt3, zdt4, zdt6 or dtlz2, found 'zdt5'")) << bad.out;
}

TEST_F(PcnlPlan, RefusesBadOptionsAndFilesWithClearMessages) {
  struct Case {
    std::string args, expect;
  };
  const std::string broken = dir_ + "/broken.toml";
  {
    std::ifstream in(kPhantom);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string t = ss.str();
    t.replace(t.find("kind = \"stone\""), 14, "kind = \"rock\"");
    std::ofstream(broken) << t;
  }
  const Case cases[] = {
      {"plan " + kPhantom + " --pick best",
       "--pick: expected knee, weights w1,w2,w3,w4, safest, shortest or index N, found 'best'"},
      {"plan " + kPhantom + " --pick weights 1,2", "--pick weights: expected 4 numbers"},
      {"plan " + kPhantom + " --target kidney", "--target: no target \"kidney\""},
      {"plan " + kPhantom + " --entry back", "--entry: no entry \"back\""},
      {"plan " + kPhantom + " --pop 9", "--pop: expected an even number"},
      {"plan " + kPhantom + " --pop 7", "--pop: expected an integer from 8 to 100000"},
      {"plan " + broken, "broken.toml:"},
      {"plan " + broken, "kind: expected \"stone\" or \"calyx\", found \"rock\""},
      {"plan /nonexistent.toml", "/nonexistent.toml"},
      {"show " + dir_ + "/phantom/path.toml", "show: --scenario SCENARIO is required"},
      {"frobnicate", "unknown subcommand 'frobnicate'"},
      {"plan", "plan: SCENARIO is required"},
      {"choose", "choose: PARETO is required"},
      {"choose " + dir_ + "/phantom/pareto.toml", "choose: --scenario SCENARIO is required"},
      {"choose " + dir_ + "/phantom/pareto.toml --scenario " + kPhantom + " --index 100000",
       "--index: expected a candidate of " + dir_ + "/phantom/pareto.toml, 0 to "},
      {"choose " + dir_ + "/phantom/pareto.toml --scenario " + kPhantom + " --index -1",
       "--index: expected an integer from 0 to 100000"},
      {"choose " + dir_ + "/phantom/pareto.toml --scenario " + kPatient, "scenario_hash: this Pareto set was planned for"},
      {"choose " + dir_ + "/phantom/path.toml --scenario " + kPhantom, "path.toml:"},
  };
  for (const Case& c : cases) {
    const ToolRun r = tool(c.args);
    EXPECT_EQ(r.status, 2) << c.args << "\n" << r.out;
    EXPECT_TRUE(has(r.out, c.expect)) << c.args << "\n" << r.out;
  }
}

}  // namespace
