// pcnld as a user runs it: the whole procedure from a script on virtual time with a recorded
// demonstration; the daemon on real time stepped through its control socket by pcnl-step, then
// killed mid-run, leaving a log that reads cleanly up to its last flush; bad input refused.
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "src/field/demonstration.hpp"
#include "src/telemetry/record.hpp"
#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;
namespace fs = std::filesystem;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const pcnl::testing::PlanFixture& planned() { return pcnl::testing::small_plan("pcnld-cli"); }

std::string write(const std::string& name, const std::string& text) {
  const std::string f = planned().dir + "/" + name;
  std::ofstream(f) << text;
  return f;
}

TEST(Pcnld, RunsTheProcedureFromAScriptOnVirtualTimeAndRecordsADemonstration) {
  const pcnl::testing::PlanFixture& p = planned();
  const std::string script = write("full.script", "wait Standby 10\nselect-path " + std::to_string(p.candidate) +
                                                      "\nstep\nwait AwaitIncision 30\nstep\nwait AtCalyx 30\nstep\n"
                                                      "wait Teleop 20\nrecord start\nsleep 3\nrecord stop\nstep\n"
                                                      "wait Complete 40\nstatus\n");
  const std::string log = p.dir + "/full.log", demos = p.dir + "/demos";
  const ToolRun r = run_tool("pcnld", "--config config/sim.toml --virtual-time --operator expert --path " + p.path +
                                          " --socket '' --log " + log + " --demo-dir " + demos + " --script " + script);
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Retraction/Withdrawing")) << r.out;
  EXPECT_TRUE(has(r.out, "\"state\":\"Procedure/Retraction/Complete\"")) << r.out;
  EXPECT_TRUE(has(r.out, "bending-compensated")) << r.out;
  EXPECT_TRUE(has(r.out, "\"trips\":0")) << r.out;

  // The demonstration is in the field's CSV format, 3 s at 1 kHz, calyx toward the stone.
  const pcnl::field::Demonstration d = pcnl::field::read_demonstration(demos + "/demo-001.csv");
  EXPECT_GT(d.points.size(), 2900u);
  EXPECT_GT(pcnl::field::arc_length(d.points), 0.003) << "the expert moved toward the stone";

  const ToolRun rep = run_tool("pcnl-log", "report " + log + " --path " + p.path + " --scenario config/scenarios/phantom.toml");
  ASSERT_EQ(rep.status, 0) << rep.out;
  EXPECT_TRUE(has(rep.out, "retraction: the tool ended outside the body")) << rep.out;
  EXPECT_TRUE(std::regex_search(rep.out, std::regex("run: [0-9.]+ s, [0-9]+ ticks, 0 interlock trips"))) << rep.out;
}

TEST(Pcnld, SteppedThroughItsSocketThenKilledLeavesALogThatReadsCleanly) {
  const pcnl::testing::PlanFixture& p = planned();
  const std::string sock = p.dir + "/pcnld.sock", log = p.dir + "/killed.log";
  pcnl::testing::ChildProcess d({pcnl::testing::bin_dir() + "/pcnld", "--config", "config/sim.toml", "--no-realtime", "--path",
                                 p.path, "--socket", sock, "--log", log});
  for (int k = 0; k < 300 && !fs::exists(sock); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_TRUE(fs::exists(sock)) << "pcnld did not open its socket";
  const std::string st = "--socket " + sock + " --timeout 10 ";
  ToolRun r = run_tool("pcnl-step", st + "'wait Standby 30' 'select-path " + std::to_string(p.candidate) + "' step status");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Incision/Approach")) << r.out;
  r = run_tool("pcnl-step", st + "'select-path 9999'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "refused: select-path")) << r.out;
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the approach runs; flushes every 0.5 s
  kill(d.pid(), SIGKILL);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const pcnl::telemetry::LogContents c = pcnl::telemetry::read_log(log);
  EXPECT_NE(c.end, pcnl::telemetry::LogEnd::corrupt) << c.problem;
  ASSERT_GT(c.records.size(), 500u) << "records up to the last flush";
  bool approached = false;
  for (const auto& rec : c.records) approached |= rec.phase == 1;
  EXPECT_TRUE(approached) << "the log holds the incision phase it was killed in";
  for (std::size_t i = 1; i < c.records.size(); ++i) ASSERT_EQ(c.records[i].tick, c.records[i - 1].tick + 1) << "no gap at " << i;
}

TEST(Pcnld, RefusesBadInputWithAClearMessage) {
  const pcnl::testing::PlanFixture& p = planned();
  ToolRun r = run_tool("pcnld", "");
  EXPECT_EQ(r.status, 2) << r.out;
  // GIVEN no --config and no box.toml in reach WHEN started THEN refused naming every place looked in (the
  // box config is found by the tools' search order now, no longer required; never the repository's
  // box.toml here: that would reach for the real robot)
  if (!fs::exists("/etc/pcnl/box.toml")) {
    const fs::path empty = fs::path(p.dir) / "no-config";
    fs::create_directories(empty);
    r = pcnl::testing::run_shell("cd '" + empty.string() + "' && PCNL_CONFIG_DIR='" + empty.string() + "' '" +
                                 fs::absolute(pcnl::testing::bin_dir()).string() + "/pcnld' --path " + p.path);
    EXPECT_EQ(r.status, 2);
    EXPECT_TRUE(has(r.out, "box.toml: no such config file; looked in " + (empty / "box.toml").string() +
                               ", /etc/pcnl/box.toml, config/box.toml"))
        << r.out;
  }
  r = run_tool("pcnld", "--config config/sim.toml --virtual-time --arm 127.0.0.1:1");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "--virtual-time needs every device simulated")) << r.out;
  r = run_tool("pcnld", "--config config/sim.toml --arm nohost");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "expected HOST:PORT")) << r.out;
  r = run_tool("pcnld", "--config config/sim.toml --operator robot");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "expected expert or novice")) << r.out;
  // GIVEN a duration that would overflow duration * 1e9 ns WHEN started THEN refused before anything runs
  r = run_tool("pcnld", "--config config/sim.toml --virtual-time --duration 1e300");
  EXPECT_EQ(r.status, 2);
  EXPECT_TRUE(has(r.out, "--duration: expected a value in [0, 1e7] s (0: until stopped), found 1e+300 s")) << r.out;

  const std::string bad_cfg =
      write("bad.toml", "[box]\nrobot = \"x\"\nsafety = \"y\"\nbending = \"z\"\n[arm]\nbackend = \"ethercat\"\n");
  r = run_tool("pcnld", "--config " + bad_cfg);
  EXPECT_NE(r.status, 0);
  EXPECT_TRUE(has(r.out, "arm.backend")) << r.out;
  EXPECT_TRUE(has(r.out, "expected \"sim\" or \"tcp\", found \"ethercat\"")) << r.out;

  const std::string edited = write("edited-path.toml", "not a path file\n");
  r = run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --duration 0.1 --path " + edited);
  EXPECT_NE(r.status, 0);
  EXPECT_TRUE(has(r.out, "edited-path.toml")) << r.out;

  // A path whose control point was moved toward the rod: refused before anything moves.
  const std::string moved = pcnl::testing::moved_toward_rod(p.path, p.dir + "/moved-path.toml");
  r = run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --duration 0.1 --path " + moved);
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "moved-path.toml:")) << r.out;
  EXPECT_TRUE(has(r.out, "closest_approach_mm: stored ")) << r.out;
  EXPECT_TRUE(has(r.out, "violates \"clearance\"")) << r.out;

  const std::string script = write("typo.script", "wait Standby 10\nstpe\n");
  r = run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --path " + p.path + " --log " + p.dir +
                            "/typo.log --script " + script);
  EXPECT_EQ(r.status, 2) << r.out;
  EXPECT_TRUE(has(r.out, "typo.script:2: error: unknown command 'stpe'")) << r.out;
  EXPECT_FALSE(has(r.out, "> wait Standby")) << "the script was checked whole before its first line ran: " << r.out;
}

TEST(Pcnld, GIVEN_a_script_with_a_bad_time_or_word_WHEN_started_THEN_it_names_the_line_and_runs_nothing) {
  const struct {
    const char *text, *says;
  } cases[] = {
      {"sleep 1e300\n", "bad.script:1: sleep: expected one duration in [0, 86400] s, found '1e300'"},
      {"sleep soon\n", "bad.script:1: sleep: expected one duration in [0, 86400] s, found 'soon'"},
      {"# waits\n\nwait Standby 1e13\n", "bad.script:3: wait Standby: expected a timeout in [0.001, 86400] s, found '1e13'"},
      {"wait Standby nan\n", "bad.script:1: wait Standby: expected a timeout in [0.001, 86400] s, found 'nan'"},
      {"wait\n", "bad.script:1: wait: expected a state (or part of its path) and an optional timeout in seconds"},
      {"status\ncrash now\n", "bad.script:2: crash: expected assert or segv, found 'now'"},
  };
  for (const auto& c : cases) {
    const std::string script = write("bad.script", c.text);
    const ToolRun r = run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --script " + script);
    EXPECT_EQ(r.status, 2) << c.text << r.out;
    EXPECT_TRUE(has(r.out, c.says)) << c.text << r.out;
    EXPECT_FALSE(has(r.out, " up (")) << "the box was brought up before the script was checked: " << r.out;
  }
}

}  // namespace
