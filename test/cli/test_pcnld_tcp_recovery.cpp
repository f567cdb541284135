// Fail safe on the TCP emulator (issue 16, points 3 and 4): pcnld drives the arm on
// meca500-sim over loopback, in real time, with the Falcon and the CAN node simulated.
//   - the fatal path's last bytes to the arm are what the emulator received last (its journal);
//   - after an e-stop: release, reset, a fresh pedal press and resume move the arm again and the
//     procedure carries on;
//   - after the emulator is killed and restarted: the driver reconnects by itself, waits for
//     `activate`, and the procedure resumes — all from the console, as an operator would.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::ChildProcess;
using pcnl::testing::run_shell;
using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;
namespace fs = std::filesystem;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

const pcnl::testing::PlanFixture& plan() { return pcnl::testing::small_plan("pcnld-tcp"); }

// meca500-sim on a port (0: any), journaling what it receives.
struct Emulator {
  explicit Emulator(int at_port, const std::string& journal) {
    proc = std::make_unique<ChildProcess>(std::vector<std::string>{pcnl::testing::bin_dir() + "/meca500-sim", "--port",
                                                                   std::to_string(at_port), "--journal", journal});
    const std::string l = proc->read_line(10);
    EXPECT_EQ(l.rfind("port ", 0), 0u) << "meca500-sim did not start: '" << l << "'";
    this->port = l.rfind("port ", 0) == 0 ? std::stoi(l.substr(5)) : 0;
  }
  std::unique_ptr<ChildProcess> proc;
  int port = 0;
};

std::string read_file(const std::string& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TEST(PcnldTcp, TheFatalPathsLastBytesToTheArmAreVelocityZeroThenPause) {
  const pcnl::testing::PlanFixture& p = plan();
  const std::string journal = p.dir + "/fatal.journal", script = p.dir + "/fatal.script", log = p.dir + "/fatal.log";
  Emulator emu(0, journal);
  ASSERT_GT(emu.port, 0);
  std::ofstream(script) << "wait Standby 30\nselect-path " << p.candidate << "\nstep\nsleep 1.5\ncrash assert\n";
  const ToolRun r = run_shell("PCNL_TEST_HOOKS=1 " + pcnl::testing::bin_dir() + "/pcnld --config config/sim.toml --no-realtime " +
                              "--socket '' --arm 127.0.0.1:" + std::to_string(emu.port) + " --path " + p.path + " --log " + log +
                              " --script " + script + " 2>&1");
  EXPECT_EQ(r.status, 70) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Incision/Approach")) << r.out;
  // The emulator journals a frame when it reads it: poll for the last ones.
  std::string j;
  for (int k = 0; k < 300 && !has(j, "disconnected"); ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    j = read_file(journal);
  }
  const std::size_t vel = j.rfind("1 MoveJointsVel(0,0,0,0,0,0)\n1 PauseMotion\n");
  ASSERT_NE(vel, std::string::npos) << j.substr(j.size() > 600 ? j.size() - 600 : 0);
  const std::string after = j.substr(vel + std::string("1 MoveJointsVel(0,0,0,0,0,0)\n1 PauseMotion\n").size());
  EXPECT_EQ(after, "1 disconnected\n") << "nothing after the pause but the end of the connection";
  EXPECT_TRUE(has(j, "1 MoveJointsVel(")) << "the approach was streaming velocities";
}

TEST(PcnldTcp, AfterAnEstopResetAFreshPedalPressAndResumeTheArmMovesAgain) {
  const pcnl::testing::PlanFixture& p = plan();
  const std::string journal = p.dir + "/estop.journal", script = p.dir + "/estop.script";
  Emulator emu(0, journal);
  ASSERT_GT(emu.port, 0);
  std::ofstream(script) << "wait Standby 30\nselect-path " << p.candidate
                        << "\nstep\nsleep 0.8\nsim estop press\nwait Fault/EStop 5\nsleep 0.5\nsim estop release\nsleep 0.3\n"
                           "reset\nwait Paused 5\nsim pedal release\nsleep 0.1\nsim pedal press\nsleep 0.2\nresume\n"
                           "wait AwaitIncision 30\nstatus\n";
  const ToolRun r =
      run_shell(pcnl::testing::bin_dir() + "/pcnld --config config/sim.toml --no-realtime --socket '' --arm 127.0.0.1:" +
                std::to_string(emu.port) + " --path " + p.path + " --log " + p.dir + "/estop.log --script " + script + " 2>&1");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok resume: Procedure/Incision/Approach")) << r.out;
  EXPECT_TRUE(has(r.out, "\"state\":\"Procedure/Incision/AwaitIncision\"")) << r.out;
  const std::string j = read_file(journal);
  const std::size_t clear = j.find("1 ClearMotion"), resume = j.find("1 ResumeMotion", clear == std::string::npos ? 0 : clear);
  EXPECT_NE(clear, std::string::npos) << "the e-stop cleared the robot's motion";
  EXPECT_NE(resume, std::string::npos) << "and the driver resumed it before moving again";
}

TEST(PcnldTcp, AfterTheEmulatorIsKilledAndRestartedTheArmReconnectsAndOnActivateTheProcedureResumes) {
  const pcnl::testing::PlanFixture& p = plan();
  const std::string sock = p.dir + "/drop.sock", j1 = p.dir + "/drop1.journal", j2 = p.dir + "/drop2.journal";
  auto emu = std::make_unique<Emulator>(0, j1);
  const int port = emu->port;
  ASSERT_GT(port, 0);
  ChildProcess d({pcnl::testing::bin_dir() + "/pcnld", "--config", "config/sim.toml", "--no-realtime", "--arm",
                  "127.0.0.1:" + std::to_string(port), "--path", p.path, "--socket", sock, "--log", p.dir + "/drop.log"});
  for (int k = 0; k < 300 && !fs::exists(sock); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(sock)) << "pcnld did not open its control socket";
  const std::string st = "--socket " + sock + " --timeout 20 ";
  ToolRun r =
      run_tool("pcnl-step", st + "'wait Standby 30' 'select-path " + std::to_string(p.candidate) + "' step 'wait Approach 10'");
  ASSERT_EQ(r.status, 0) << r.out;
  kill(emu->proc->pid(), SIGKILL);
  r = run_tool("pcnl-step", st + "'wait Fault/ControlledStop 10' status");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "reconnecting")) << r.out;
  r = run_tool("pcnl-step", st + "activate");
  EXPECT_TRUE(has(r.out, "refused: activate: no device is waiting")) << "not before the link is back: " << r.out;

  emu = std::make_unique<Emulator>(port, j2);  // the same port
  ASSERT_EQ(emu->port, port);
  bool back = false;
  for (int k = 0; k < 100 && !back; ++k) {
    r = run_tool("pcnl-step", st + "--json status");
    back = has(r.out, "\"arm\":{\"lifecycle\":\"inactive\"");
    if (!back) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(back) << "the driver reconnected by itself: " << r.out;
  r = run_tool("pcnl-step", st + "activate");
  ASSERT_TRUE(has(r.out, "ok activate")) << r.out;
  bool up = false;
  for (int k = 0; k < 150 && !up; ++k) {
    r = run_tool("pcnl-step", st + "--json status");
    up = has(r.out, "\"arm\":{\"lifecycle\":\"active\"");
    if (!up) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(up) << r.out;
  r = run_tool("pcnl-step", st + "reset 'wait Paused 5' 'sim pedal release'");
  ASSERT_EQ(r.status, 0) << r.out;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // longer than the node's debounce
  r = run_tool("pcnl-step", st + "'sim pedal press'");
  ASSERT_EQ(r.status, 0) << r.out;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the node reports the press
  r = run_tool("pcnl-step", st + "resume 'wait AwaitIncision 30' status");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "AwaitIncision")) << r.out;
  const std::string j = read_file(j2);  // a new robot: activated and homed on the operator's command
  EXPECT_TRUE(has(j, "1 ActivateRobot") && has(j, "1 Home")) << j.substr(0, 600);
}

}  // namespace
