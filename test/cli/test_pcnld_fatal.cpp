// The fatal path end to end (issue 16, point 3): a child pcnld on simulated devices is made to
// hit an assertion and a SIGSEGV through the test-only `crash` script line, in the middle of
// navigation (the arm moving, the Falcon rendering the guidance force). What the simulated
// devices received last (the fatal path's witness), the log's last record, the exit status and
// the time the path took are checked; the trigger is refused without PCNL_TEST_HOOKS=1.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "fsm/states.hpp"
#include "src/telemetry/record.hpp"
#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_shell;
using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;
namespace fs = std::filesystem;
namespace tel = pcnl::telemetry;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const pcnl::testing::PlanFixture& plan() { return pcnl::testing::small_plan("pcnld-fatal"); }

// pcnld through the procedure to Navigation/Teleop, then `crash HOW`.
ToolRun crash_in_teleop(const std::string& how, const std::string& log, bool hooks = true) {
  const pcnl::testing::PlanFixture& p = plan();
  const std::string script = p.dir + "/crash-" + how + ".script";
  std::ofstream(script) << "wait Standby 10\nselect-path " << p.candidate
                        << "\nsim pedal press\nstep\nwait AwaitIncision 30\nstep\nwait AtCalyx 30\nstep\nwait Teleop 20\n"
                           "sleep 1\ncrash "
                        << how << "\n";
  return run_shell(std::string(hooks ? "PCNL_TEST_HOOKS=1 " : "env -u PCNL_TEST_HOOKS ") + pcnl::testing::bin_dir() +
                   "/pcnld --config config/sim.toml --virtual-time --no-realtime --operator expert --socket '' --path " + p.path +
                   " --log " + log + " --script " + script + " 2>&1");
}

// What every fatal run must show: the devices' last inputs, the log's last record, the time.
void expect_safe_end(const ToolRun& r, const std::string& log, std::uint32_t cause) {
  EXPECT_TRUE(has(r.out, "falcon: last motor command 0 0 0")) << r.out;  // zero torque
  EXPECT_TRUE(has(r.out, "arm: MoveJointsVel(0,0,0,0,0,0), PauseMotion;")) << r.out;
  EXPECT_TRUE(has(r.out, "node: last RPDO1 enable request off")) << r.out;
  EXPECT_TRUE(has(r.out, "last host heartbeat 04")) << r.out;  // "stopped"
  EXPECT_TRUE(has(r.out, "log record written and flushed")) << r.out;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("path done in ([0-9]+) us"))) << r.out;
  const long us = std::stol(m[1]);
  EXPECT_LT(us, 2'000'000) << "bounded: the log's budget is 0.5 s";  // a bound, not a speed
  ::testing::Test::RecordProperty("fatal_path_us", static_cast<int>(us));
  std::printf("      fatal path took %ld us\n", us);

  const tel::LogContents c = tel::read_log(log);
  ASSERT_GT(c.records.size(), 100u);
  EXPECT_EQ(c.end, tel::LogEnd::clean) << c.problem;
  const tel::TickRecord& last = c.records.back();
  EXPECT_TRUE(last.flags & tel::kFatal);
  EXPECT_EQ(last.tick_ns, cause);
  EXPECT_EQ(last.state, static_cast<std::uint32_t>(pcnl::fsm::StateId::teleop)) << "the state it died in";
  bool force_rendered = false;  // the zero torque above undid a real force
  for (const tel::TickRecord& t : c.records) force_rendered |= t.force[0] != 0 || t.force[1] != 0 || t.force[2] != 0;
  EXPECT_TRUE(force_rendered);
  const ToolRun info = run_tool("pcnl-log", "info " + log);
  EXPECT_TRUE(has(info.out, "ended by the fatal path")) << info.out;
}

TEST(PcnldFatal, GivenASegfaultInTeleopThenTheDevicesAreStoppedTheLogSaysWhyAndTheExitIs139) {
  const std::string log = plan().dir + "/segv.log";
  const ToolRun r = crash_in_teleop("segv", log);
  EXPECT_EQ(r.status, 128 + 11) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: fatal: SIGSEGV")) << r.out;
  expect_safe_end(r, log, 11);
}

TEST(PcnldFatal, GivenAFailedAssertionInTeleopThenTheSameSafeEndAndExit70) {
  const std::string log = plan().dir + "/assert.log";
  const ToolRun r = crash_in_teleop("assert", log);
  EXPECT_EQ(r.status, 70) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld: fatal: assertion pcnld-test:1")) << r.out;
  expect_safe_end(r, log, tel::kFatalAssertion + 1);
}

TEST(PcnldFatal, WithoutTheTestHookTheTriggerIsRefusedAndNothingCrashes) {
  const std::string log = plan().dir + "/refused.log";
  const ToolRun r = crash_in_teleop("segv", log, false);
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "crash: a test hook: refused unless PCNL_TEST_HOOKS=1")) << r.out;
  EXPECT_FALSE(has(r.out, "pcnld: fatal:")) << r.out;
}

TEST(PcnldFatal, TheSystemdUnitNeverRestartsTheDaemon) {
  std::ifstream in("tools/install/pcnld.service");
  ASSERT_TRUE(in) << "run from the repository root";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  EXPECT_TRUE(std::regex_search(text, std::regex("\\nRestart=no\\n"))) << "a crashed box is restarted by a person, into Boot";
}

}  // namespace
