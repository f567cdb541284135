// pcnld's console as an operator meets it: on a simulated box `sim …` works the simulated
// devices through pcnl-step (an unknown action is named, with the list); idle connections never
// lock an operator out; an observer connection may watch but not command; a script's `sim` lines
// are answered as the console's; `load-plan FILE` from pcnl-step loads a path file in Standby
// (re-checked, logged with its hash), refuses a tampered one and any outside Standby.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"
#include "test/support/unix_socket.hpp"

namespace {

using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;
namespace fs = std::filesystem;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// `out` without pcnld's journal lines (`pcnld: t 0.511 s: …` on stderr), which its writer
/// thread prints when it gets to them: under qemu-user, between a script line and its reply.
std::string without_journal(const std::string& out) {
  std::string kept;
  std::size_t at = 0;
  while (at < out.size()) {
    const std::size_t end = std::min(out.find('\n', at), out.size());
    if (out.compare(at, 9, "pcnld: t ") != 0) kept.append(out, at, end + 1 - at);
    at = end + 1;
  }
  return kept;
}

/// pcnld on the simulated box, real time, its socket in the test's temporary directory.
struct Daemon {
  std::string dir, sock;
  pcnl::testing::ChildProcess child;
  explicit Daemon(const std::string& name)
      : dir(::testing::TempDir() + "/pcnld-console-" + name + "-" + std::to_string(getpid())),
        sock(dir + "/pcnld.sock"),
        child((fs::create_directories(dir),
               std::vector<std::string>{pcnl::testing::bin_dir() + "/pcnld", "--config", "config/sim.toml", "--no-realtime",
                                        "--socket", sock, "--log", dir + "/run.log"})) {
    for (int k = 0; k < 1500 && !fs::exists(sock); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ToolRun step(const std::string& args) const { return run_tool("pcnl-step", "--socket " + sock + " --timeout 10 " + args); }
};

int connect_to(const std::string& path) { return pcnl::testing::connect_unix(path); }

/// Sends `text` on fd and reads until `lines` reply lines came (or 10 s).
std::string talk(int fd, const std::string& text, int lines) {
  EXPECT_EQ(write(fd, text.data(), text.size()), static_cast<ssize_t>(text.size()));
  std::string got;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::count(got.begin(), got.end(), '\n') < lines && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    char b[4096];
    const ssize_t n = recv(fd, b, sizeof b, MSG_DONTWAIT);
    if (n > 0) got.append(b, static_cast<std::size_t>(n));
    else std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return got;
}

/// Polls status until its JSON contains `part` (or 10 s); the last reply.
std::string status_until(const Daemon& d, const std::string& part) {
  std::string last;
  for (int k = 0; k < 100; ++k) {
    last = d.step("--json status").out;
    if (has(last, part)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return last;
}

TEST(PcnldConsole, OnASimulatedBoxSimCommandsWorkTheSimulatedPedal) {
  // GIVEN pcnld on the simulated box
  const Daemon d("sim");
  ASSERT_TRUE(fs::exists(d.sock)) << "pcnld did not open its socket";
  // WHEN the operator releases the simulated enable pedal from pcnl-step
  ToolRun r = d.step("'sim pedal release'");
  // THEN it is done, and the safety node reports the pedal up
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok sim pedal release")) << r.out;
  EXPECT_TRUE(has(status_until(d, "\"pedal\":false"), "\"pedal\":false"));
  // AND pressing it again brings it down
  r = d.step("'sim  pedal  press'");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok sim pedal press")) << r.out;
  EXPECT_TRUE(has(status_until(d, "\"pedal\":true"), "\"pedal\":true"));
  // AND an action the world does not know is refused with the list it accepts
  r = d.step("'sim pedal stamp'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "error: sim pedal stamp: unknown action; expected one of: pedal press|release")) << r.out;
}

TEST(PcnldConsole, IdleConnectionsNeverLockAnOperatorOutAndObserversOnlyWatch) {
  // GIVEN pcnld with a dozen connections that say nothing (eight used to lock everyone out)
  const Daemon d("idle");
  ASSERT_TRUE(fs::exists(d.sock)) << "pcnld did not open its socket";
  std::vector<int> idle;
  for (int i = 0; i < 12; ++i) idle.push_back(connect_to(d.sock));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  // WHEN an operator asks for the status
  const ToolRun r = d.step("status");
  // THEN it is answered
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_FALSE(has(r.out, "busy")) << r.out;
  // AND an observer may read the status but not step the procedure
  const int obs = connect_to(d.sock);
  ASSERT_GE(obs, 0);
  const std::string got = talk(obs, "observe\nstatus\nstep\n", 3);
  EXPECT_TRUE(has(got, "ok observe: this connection is a read-only observer")) << got;
  EXPECT_TRUE(has(got, "\nok {\"state\":")) << got;
  EXPECT_TRUE(has(got, "error: step: refused: observers may only send status and estop")) << got;
  ::close(obs);
  for (int fd : idle) ::close(fd);
}

TEST(PcnldConsole, AScriptsSimLinesAreAnsweredAsTheConsolesAndAnUnknownOneStopsIt) {
  // GIVEN a script that releases the pedal, then names an action the world does not know
  const std::string dir = ::testing::TempDir() + "/pcnld-console-script-" + std::to_string(getpid());
  fs::create_directories(dir);
  const std::string script = dir + "/sim.script";
  std::ofstream(script) << "wait Standby 30\nsim pedal release\nsim pedal stamp\nstatus\n";
  // WHEN pcnld runs it on the simulated box
  const ToolRun r =
      run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --log " + dir + "/run.log --script " + script);
  // THEN the first is done, the second stops the script with the list of actions, status never runs
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(without_journal(r.out), "> sim pedal release\nok sim pedal release")) << r.out;
  EXPECT_TRUE(has(r.out, "error: sim pedal stamp: unknown action; expected one of: pedal press|release")) << r.out;
  EXPECT_FALSE(has(r.out, "> status")) << r.out;
}

TEST(PcnldConsole, AScriptLoadsAPlanWhileTheLoopTicksOnAndSelectsIt) {
  // GIVEN a script that loads a pcnl-plan path file by a relative name, then selects it
  const pcnl::testing::PlanFixture& plan = pcnl::testing::small_plan("pcnld-console-load-plan");
  const std::string dir = ::testing::TempDir() + "/pcnld-console-script-plan-" + std::to_string(getpid());
  fs::create_directories(dir);
  const std::string script = dir + "/plan.script", n = std::to_string(plan.candidate);
  std::ofstream(script) << "wait Standby 30\nload-plan " << fs::relative(plan.path).string() << "\nselect-path " << n
                        << "\nstep\nwait Approach 5\n";
  // WHEN pcnld runs it on the simulated box
  const ToolRun r =
      run_tool("pcnld", "--config config/sim.toml --virtual-time --socket '' --log " + dir + "/run.log --script " + script);
  // THEN the plan is loaded and selected, and the procedure starts along it
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok load-plan: path #" + n)) << r.out;
  EXPECT_TRUE(has(r.out, "ok select-path: Standby")) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Incision/Approach")) << r.out;
}

TEST(PcnldConsole, LoadPlanFromPcnlStepLoadsAPathFileInStandbyRefusesABadOneAndAnyOutsideStandby) {
  // GIVEN pcnld started without a path, and a plan from pcnl-plan named relative to the shell's directory
  const pcnl::testing::PlanFixture& plan = pcnl::testing::small_plan("pcnld-console-load-plan");
  const std::string relative = fs::relative(plan.path).string();
  std::string log;
  const std::string n = std::to_string(plan.candidate);
  {
    Daemon d("load-plan");
    ASSERT_TRUE(fs::exists(d.sock)) << "pcnld did not open its socket";
    ASSERT_TRUE(has(status_until(d, "\"state\":\"Standby\""), "Standby"));
    EXPECT_TRUE(has(d.step("status").out, "no plan loaded: load-plan FILE"));
    // WHEN a tampered copy is loaded THEN the re-check refuses it, naming the file, and nothing changed
    const std::string moved = pcnl::testing::moved_toward_rod(plan.path, d.dir + "/moved.toml");
    ToolRun r = d.step("'load-plan " + moved + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_TRUE(has(r.out, "error: load-plan: " + moved)) << r.out;
    EXPECT_TRUE(has(r.out, "(nothing changed)")) << r.out;
    EXPECT_TRUE(has(d.step("status").out, "no plan loaded")) << "still no plan";
    // WHEN the real one is loaded by its relative name THEN pcnld got the absolute one and offers its candidate
    r = d.step("'load-plan " + relative + "'");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(has(r.out, "ok load-plan: path #" + n)) << r.out;
    EXPECT_TRUE(has(r.out, fs::absolute(plan.path).lexically_normal().string())) << r.out;
    EXPECT_TRUE(has(r.out, "select-path " + n)) << r.out;
    // AND the procedure starts along it
    r = d.step("'select-path " + n + "' step");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_TRUE(has(r.out, "ok step: Procedure/Incision/Approach")) << r.out;
    // WHEN a plan is loaded now THEN it is refused with the state it is in
    r = d.step("'load-plan " + plan.path + "'");
    EXPECT_EQ(r.status, 1) << r.out;
    EXPECT_TRUE(has(r.out, "refused: load-plan: only in Standby, and the procedure is in Procedure/Incision")) << r.out;
    log = d.dir + "/run.log";
  }  // pcnld stopped (SIGTERM): its log closed
  // AND the log has the plan with its hash and each load-plan command with its reply
  const ToolRun ev = run_tool("pcnl-log", "events " + log);
  const std::string file = fs::absolute(plan.path).lexically_normal().string();
  EXPECT_TRUE(has(ev.out, "plan           path " + file + " (load-plan, candidate " + n + ") (fnv1a64 ")) << ev.out;
  EXPECT_TRUE(has(ev.out, ": load-plan " + file + " -> ok load-plan: path #" + n)) << ev.out;
  EXPECT_TRUE(has(ev.out, "/moved.toml -> error: load-plan: ")) << ev.out;
  EXPECT_TRUE(has(ev.out, ": load-plan " + plan.path + " -> refused: load-plan: only in Standby")) << ev.out;
}

}  // namespace
