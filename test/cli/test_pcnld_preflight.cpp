// pcnld --check as an engineer runs it before a procedure: one table row per check, the exit
// status that the table's verdicts imply, every device checked even after one failed, the rule
// for missing real-time rights (warn on a simulated box, fail with a real device), each file's
// SHA-256 as sha256sum computes it, the path checked against its scenario, and bad input refused.
// No latency or timing figure is asserted: the host is shared and noisy.
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_shell;
using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const char* kRows[] = {"config box",    "config robot", "config safety", "config bending",     "config scenario",  "config path",
                       "config field",  "device arm",   "device haptic", "device safety node", "clock resolution", "clock steady",
                       "rt SCHED_FIFO", "rt mlockall",  "rt cpu",        "rt kernel",          "latency"};

struct Row {
  std::string verdict, detail;
};

// The table's rows by check name ("  NAME   VERDICT DETAIL").
std::map<std::string, Row> rows_of(const std::string& out) {
  std::map<std::string, Row> rows;
  const std::regex line("^  (\\S.*?) +(pass|warn|fail) (.*)$");
  std::istringstream in(out);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (std::regex_match(l, m, line)) rows[m[1]] = {m[2], m[3]};
  }
  return rows;
}

// Every row present, and the exit status the verdicts imply (1 with any fail, else 0).
void expect_consistent(const ToolRun& r, const std::map<std::string, Row>& rows) {
  bool failed = false;
  for (const char* name : kRows) {
    const auto it = rows.find(name);
    ASSERT_NE(it, rows.end()) << "no row " << name << " in\n" << r.out;
    failed = failed || it->second.verdict == "fail";
  }
  EXPECT_EQ(rows.size(), std::size(kRows)) << r.out;
  EXPECT_EQ(r.status, failed ? 1 : 0) << r.out;
  EXPECT_TRUE(has(r.out, "exit " + std::to_string(r.status))) << r.out;
}

TEST(PcnldPreflight, OnTheSimulatedBoxEveryRowIsPrintedAndTheExitStatusFollowsTheTable) {
  // GIVEN the simulated box WHEN pcnld --check runs for 0.5 s THEN every row is there, the
  // devices came up and went back down, and no missing right is a failure (only a warning).
  const ToolRun r = run_tool("pcnld", "--config config/sim.toml --check --check-seconds 0.5");
  const auto rows = rows_of(r.out);
  expect_consistent(r, rows);
  for (const char* d : {"device arm", "device haptic", "device safety node"}) {
    EXPECT_EQ(rows.at(d).verdict, "pass") << r.out;
    EXPECT_TRUE(has(rows.at(d).detail, "back down to its safe state")) << r.out;
  }
  for (const char* rt : {"rt SCHED_FIFO", "rt mlockall", "rt cpu", "rt kernel"})
    EXPECT_NE(rows.at(rt).verdict, "fail") << rt << " on a simulated box\n" << r.out;
  EXPECT_TRUE(std::regex_search(rows.at("latency").detail, std::regex("median .* p99 .* p99\\.9 .* max .*tick budget"))) << r.out;
}

TEST(PcnldPreflight, EachFilesRowCarriesTheSha256ThatSha256sumComputes) {
  const ToolRun r = run_tool("pcnld", "--config config/sim.toml --check --check-seconds 0.1");
  const auto rows = rows_of(r.out);
  for (const auto& [row, file] : std::map<std::string, std::string>{{"config box", "config/sim.toml"},
                                                                    {"config robot", "config/meca500.toml"},
                                                                    {"config scenario", "config/scenarios/phantom.toml"}}) {
    const ToolRun sum = run_shell("sha256sum " + file + " | cut -c1-64");
    ASSERT_EQ(sum.status, 0) << sum.out;
    ASSERT_TRUE(rows.count(row)) << r.out;
    EXPECT_TRUE(has(rows.at(row).detail, file + " sha256 " + sum.out.substr(0, 64))) << rows.at(row).detail;
  }
}

TEST(PcnldPreflight, AnArmThatDoesNotAnswerFailsItsRowTheOthersAreStillCheckedAndMissingRightsFail) {
  // GIVEN the arm over TCP on a port where nothing listens (a real device: the strict rule)
  const ToolRun r = run_tool("pcnld", "--config config/sim.toml --arm 127.0.0.1:1 --check --check-seconds 0.1");
  const auto rows = rows_of(r.out);
  expect_consistent(r, rows);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(rows.at("device arm").verdict, "fail") << r.out;
  EXPECT_TRUE(has(rows.at("device arm").detail, "127.0.0.1:1")) << r.out;
  EXPECT_EQ(rows.at("device haptic").verdict, "pass") << r.out;
  EXPECT_EQ(rows.at("device safety node").verdict, "pass") << r.out;
  for (const char* rt : {"rt SCHED_FIFO", "rt mlockall", "rt cpu", "rt kernel"})
    EXPECT_NE(rows.at(rt).verdict, "warn") << rt << " with a real device\n" << r.out;
}

TEST(PcnldPreflight, AMissingConfigFailsItsRowAndEveryRowIsStillPrinted) {
  const ToolRun r = run_tool("pcnld", "--config /nonexistent/box.toml --check --check-seconds 0.1");
  const auto rows = rows_of(r.out);
  expect_consistent(r, rows);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(rows.at("config box").verdict, "fail") << r.out;
  EXPECT_TRUE(has(rows.at("config box").detail, "/nonexistent/box.toml: cannot open the file")) << r.out;
}

TEST(PcnldPreflight, APathFileIsCheckedAgainstItsScenarioAndATamperedOneFailsItsRow) {
  const pcnl::testing::PlanFixture& p = pcnl::testing::small_plan("pcnld-preflight");
  ToolRun r = run_tool("pcnld", "--config config/sim.toml --path " + p.path + " --check --check-seconds 0.1");
  auto rows = rows_of(r.out);
  expect_consistent(r, rows);
  EXPECT_EQ(rows.at("config path").verdict, "pass") << r.out;
  EXPECT_TRUE(std::regex_search(rows.at("config path").detail, std::regex("scenario hash [0-9a-f]{16} matches"))) << r.out;

  const std::string moved = pcnl::testing::moved_toward_rod(p.path, p.dir + "/preflight-moved.toml");
  r = run_tool("pcnld", "--config config/sim.toml --path " + moved + " --check --check-seconds 0.1");
  rows = rows_of(r.out);
  expect_consistent(r, rows);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_EQ(rows.at("config path").verdict, "fail") << r.out;
  EXPECT_TRUE(has(rows.at("config path").detail, moved)) << r.out;
  EXPECT_EQ(rows.at("config scenario").verdict, "pass") << r.out;
}

TEST(PcnldPreflight, ABadCheckSecondsIsRefusedNamingTheOption) {
  for (const char* v : {"0", "-1", "abc", "601", "nan"}) {
    const ToolRun r = run_tool("pcnld", std::string("--config config/sim.toml --check --check-seconds ") + v);
    EXPECT_EQ(r.status, 2) << v << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "--check-seconds")) << r.out;
    EXPECT_FALSE(has(r.out, "preflight:")) << "no check ran\n" << r.out;
  }
}

TEST(PcnldPreflight, CheckSecondsWithoutCheckAndCheckWithALoopOptionAreRefused) {
  ToolRun r = run_tool("pcnld", "--config config/sim.toml --check-seconds 1 --duration 0.1");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "--check-seconds S goes with --check")) << r.out;
  r = run_tool("pcnld", "--config config/sim.toml --check --duration 1");
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "--duration does not apply")) << r.out;
}

}  // namespace
