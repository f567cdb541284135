// meca500-sim over loopback, byte for byte as a client sees it: the connect transcript of the
// reference client (spec §4) with commands split at odd offsets and several per write, activation
// and homing, a move to a checkpoint, SyncCmdQueue before a get, an error and its reset, the
// second client refused, a dropped client pausing motion; a hundred clients at once (one served,
// every other refused with [3001]); a client that reconnects served again; malformed arguments
// answered [1003]; the fault channel's checks; the journal; and the tool's own refusals.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ChildProcess;

class Link {
 public:
  /// `at_once`: a non-blocking connect, so that many can be under way together.
  explicit Link(int port, bool at_once = false) {
    fd_ = socket(AF_INET, SOCK_STREAM | (at_once ? SOCK_NONBLOCK : 0), 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    const int r = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ok_ = r == 0 || (at_once && errno == EINPROGRESS);
  }
  ~Link() {
    if (fd_ >= 0) close(fd_);
  }
  /// Goes as a killed process with unread data does: the connection is reset, not closed.
  void reset() {
    const linger hard{1, 0};
    setsockopt(fd_, SOL_SOCKET, SO_LINGER, &hard, sizeof hard);
    close(fd_);
    fd_ = -1;
  }
  bool ok() const { return ok_; }
  void send_raw(const std::string& bytes) { (void)!write(fd_, bytes.data(), bytes.size()); }
  /// Sends a frame in pieces of `chunk` bytes.
  void send(const std::string& cmd, std::size_t chunk = 1000) {
    const std::string f = cmd + '\0';
    for (std::size_t i = 0; i < f.size(); i += chunk) send_raw(f.substr(i, chunk));
  }
  /// Reads frames until one starts with `prefix` (returned), skipping monitoring; "" on timeout.
  std::string until(const std::string& prefix, double timeout_s = 3.0, std::vector<std::string>* seen = nullptr) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      for (std::size_t z; (z = buf_.find('\0')) != std::string::npos;) {
        std::string f = buf_.substr(0, z);
        buf_.erase(0, z + 1);
        if (seen && !monitoring(f)) seen->push_back(f);
        if (f.rfind(prefix, 0) == 0) return f;
      }
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 20) == 1) {
        char b[8192];
        const ssize_t r = read(fd_, b, sizeof b);
        if (r <= 0) return closed_ = true, "";
        buf_.append(b, static_cast<std::size_t>(r));
      }
    }
    return "";
  }
  /// Whatever arrives within 50 ms (raw bytes, for the line-based fault channel).
  std::string read_some() {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, 50) != 1) return "";
    char b[1024];
    const ssize_t r = read(fd_, b, sizeof b);
    return r > 0 ? std::string(b, static_cast<std::size_t>(r)) : "";
  }
  bool closed() {
    until("\x01", 0.3);
    return closed_;
  }
  static bool monitoring(const std::string& f) {
    for (const char* c : {"[2026]", "[2027]", "[2200]", "[2201]", "[2210]", "[2230]"})
      if (f.rfind(c, 0) == 0) return true;
    return false;
  }

 private:
  int fd_ = -1;
  bool ok_ = false, closed_ = false;
  std::string buf_;
};

class Meca500Sim : public ::testing::Test {
 protected:
  void SetUp() override { start({}); }
  /// (Re)starts the emulator with `extra` options; the fault port is read when one is asked for.
  void start(const std::vector<std::string>& extra) {
    std::vector<std::string> argv{
        pcnl::testing::bin_dir() + "/meca500-sim", "--port", "0", "--interval-s", "0.01", "--homing-s", "0.1"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    sim_.reset();
    sim_ = std::make_unique<ChildProcess>(argv);
    const std::string l = sim_->read_line();
    ASSERT_EQ(l.rfind("port ", 0), 0u) << "meca500-sim did not start: '" << l << "'";
    port_ = std::stoi(l.substr(5));
    if (std::find(extra.begin(), extra.end(), "--fault-port") != extra.end()) {
      const std::string f = sim_->read_line();
      ASSERT_EQ(f.rfind("fault-port ", 0), 0u) << f;
      fault_port_ = std::stoi(f.substr(11));
    }
  }
  std::unique_ptr<ChildProcess> sim_;
  int port_ = 0, fault_port_ = 0;
};

/// The fault side channel: one line out, its answer line back.
class FaultLine {
 public:
  explicit FaultLine(int port) : link_(port) {}
  std::string ask(const std::string& line) {
    link_.send_raw(line + "\n");
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    std::string got;
    while (got.find('\n') == std::string::npos && std::chrono::steady_clock::now() < end) got += link_.read_some();
    return got.substr(0, got.find('\n'));
  }

 private:
  Link link_;
};

TEST_F(Meca500Sim, TheReferenceClientsConnectSequence) {
  Link c(port_);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c.until("[3000]"), "[3000][Connected to Meca500 R3 v9.1.0]");
  c.send_raw(std::string(1, '\0'));                                  // the lone NUL
  c.send_raw(std::string("-GetRobotSerial") + '\0' + "-GetFwVers");  // two frames, one split
  c.send_raw(std::string("ionFull") + '\0');
  EXPECT_EQ(c.until("[2083]"), "[2083][m500-emul]");
  EXPECT_EQ(c.until("[2082]"), "[2082][9.1.0.0-emulator]");
  c.send("-GetRealTimeMonitoring", 3);
  EXPECT_EQ(c.until("[2117]"), "[2117][]");
  c.send("-GetMonitoringInterval\n");  // newline terminates too
  EXPECT_EQ(c.until("[2116]"), "[2116][0.010000]");
  c.send("-SetRtc(1797179433)");
  c.send("-SetCtrlPortMonitoring(1)");
  EXPECT_EQ(c.until("[2096]"), "[2096][Monitoring on control port enabled/disabled]");
  EXPECT_EQ(c.until("[2007]"), "[2007][0,0,0,0,0,1,1]");
  EXPECT_EQ(c.until("[2230]").rfind("[2230][", 0), 0u) << "the monitoring stream";
}

TEST_F(Meca500Sim, ActivateHomeMoveToACheckpointSyncGetErrorAndReset) {
  Link c(port_);
  c.until("[3000]");
  c.send("SetCtrlPortMonitoring(1)");
  c.until("[2007]");
  c.send("ActivateRobot");
  EXPECT_EQ(c.until("[2000]"), "[2000][Motors activated.]");
  EXPECT_EQ(c.until("[2007]"), "[2007][1,0,0,0,0,1,1]");
  c.send("Home");
  EXPECT_EQ(c.until("[2002]"), "[2002][Homing done.]");
  EXPECT_EQ(c.until("[2007][1,1,0,0,0,1,1]"), "[2007][1,1,0,0,0,1,1]");
  c.send("SetJointVel(100)");
  c.send("MoveJoints(10, -20, 30, 0, 15, 0)");
  c.send("SetCheckpoint(8001)");
  EXPECT_EQ(c.until("[3030]"), "[3030][8001]");
  EXPECT_EQ(c.until("[3012]"), "[3012][End of block.]");
  c.send("-SyncCmdQueue(7)");
  c.send("-GetRtTargetJointPos");
  std::vector<std::string> seen;
  EXPECT_EQ(c.until("[2097]", 3.0, &seen), "[2097][7]");
  const std::string get = c.until("[2200]");
  EXPECT_NE(get.find(",10.000000,-20.000000,30.000000,0.000000,15.000000,0.000000]"), std::string::npos) << get;
  c.send("MoveJoints(0,0,0,0,999,0)");
  EXPECT_EQ(c.until("[1007]").rfind("[1007][", 0), 0u);
  EXPECT_EQ(c.until("[2007]"), "[2007][1,1,0,1,1,1,1]");
  c.send("MoveJoints(0,0,0,0,0,0)");
  EXPECT_EQ(c.until("[1011]"), "[1011][The robot is already in error.]");
  c.send("ResetError");
  EXPECT_EQ(c.until("[2005]"), "[2005][The error was reset.]");
  EXPECT_EQ(c.until("[2007]"), "[2007][1,1,0,0,1,1,1]");
  c.send("ResumeMotion");
  EXPECT_EQ(c.until("[2043]"), "[2043][Motion resumed.]");
  c.send("Frobnicate(1)");
  EXPECT_EQ(c.until("[1001]"), "[1001][Empty command or command unrecognized. - Command: 'Frobnicate(1)']");
  c.send(std::string(2000, 'x'));
  EXPECT_EQ(c.until("[3003]"), "[3003][Command too long.]");
}

TEST_F(Meca500Sim, ASecondClientIsRefusedAndADroppedClientPausesMotion) {
  auto first = std::make_unique<Link>(port_);
  first->until("[3000]");
  {
    Link second(port_);
    EXPECT_EQ(second.until("[300"), "[3001][Another user is already connected, closing connection.]");
    EXPECT_TRUE(second.closed());
  }
  first->send("SetCtrlPortMonitoring(1)");
  first->send("ActivateRobot");
  first->send("Home");
  first->until("[2002]");
  first->send("SetJointVel(5)");
  first->send("MoveJoints(90,0,0,0,0,0)");
  first->until("[2007][1,1,0,0,0,0,0]");  // moving
  first.reset();                          // the client drops mid-move
  usleep(100000);                         // until the emulator has seen it go
  Link next(port_);
  EXPECT_EQ(next.until("[3000]"), "[3000][Connected to Meca500 R3 v9.1.0]");
  next.send("SetCtrlPortMonitoring(1)");
  const std::string st = next.until("[2007]");
  EXPECT_EQ(st.substr(0, 16), "[2007][1,1,0,0,1") << "pm = 1 after the drop: " << st;
}

TEST(Meca500SimTool, HelpAndRefusals) {
  const std::string bin = pcnl::testing::bin_dir() + "/meca500-sim";
  EXPECT_EQ(std::system((bin + " --help >/dev/null").c_str()), 0);
  const int remote = std::system((bin + " --host 0.0.0.0 --port 0 >/dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(remote), 2) << "binding beyond loopback needs --allow-remote";
  const int bad = std::system((bin + " --port 70000 >/dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(bad), 2);
}

TEST_F(Meca500Sim, AHundredClientsAtOnceAreEachAnsweredExactlyOneIsServed) {
  // GIVEN an emulator with no client WHEN a hundred connect at once (non-blocking, no reads yet)
  std::vector<std::unique_ptr<Link>> links;
  for (int i = 0; i < 100; ++i) {
    links.push_back(std::make_unique<Link>(port_, true));
    ASSERT_TRUE(links.back()->ok()) << i;
  }
  // THEN every one gets [3000] or [3001] within one bound for the whole burst (a generous
  // timeout, not a speed: a connection the emulator does not take at once waits for the SYN
  // retransmissions, 1 s, 3 s, 7 s…, which is how a listen backlog of 4 left most unanswered)
  std::vector<std::string> greeting(links.size());
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  for (bool pending = true; pending && std::chrono::steady_clock::now() < end;) {
    pending = false;
    for (std::size_t i = 0; i < links.size(); ++i) {
      if (greeting[i].empty()) greeting[i] = links[i]->until("[300", 0.001);
      pending = pending || greeting[i].empty();
    }
  }
  // AND exactly one is served, and the refused are closed
  int served = 0, refused = 0;
  for (std::size_t i = 0; i < links.size(); ++i) {
    if (greeting[i] == "[3000][Connected to Meca500 R3 v9.1.0]") {
      ++served;
    } else if (greeting[i] == "[3001][Another user is already connected, closing connection.]") {
      ++refused;
      EXPECT_TRUE(links[i]->closed());
    } else {
      ADD_FAILURE() << "connection " << i << ": neither [3000] nor [3001]: '" << greeting[i] << "'";
    }
  }
  EXPECT_EQ(served, 1);
  EXPECT_EQ(refused, 99);
}

TEST_F(Meca500Sim, AControllerThatReconnectsIsServedAgain) {
  for (int round = 0; round < 6; ++round) {
    // GIVEN a client that was served, streamed monitoring, sent a burst and went away without
    // waiting: closed, or (every other round) reset, as a killed controller's connection is
    {
      Link c(port_);
      ASSERT_EQ(c.until("[300"), "[3000][Connected to Meca500 R3 v9.1.0]") << "round " << round;
      c.send("SetCtrlPortMonitoring(1)");
      c.until("[2230]");
      std::string burst;
      for (int i = 0; i < 200; ++i) burst += "GetStatusRobot" + std::string(1, '\0');
      c.send_raw(burst);
      if (round % 2) c.reset();
    }
    // WHEN it connects again at once THEN it is served, not refused by its own old connection,
    // and the greeting is the first thing it gets (nothing meant for the old connection)
    Link again(port_);
    std::vector<std::string> seen;
    EXPECT_EQ(again.until("[300", 3.0, &seen), "[3000][Connected to Meca500 R3 v9.1.0]") << "round " << round;
    ASSERT_FALSE(seen.empty());
    EXPECT_EQ(seen.front(), "[3000][Connected to Meca500 R3 v9.1.0]") << "round " << round;
    again.send("-SyncCmdQueue(42)");
    EXPECT_EQ(again.until("[2097]"), "[2097][42]") << "and answered";
    EXPECT_TRUE(again.until("[2230]", 0.3).empty()) << "monitoring is off until this client asks for it";
  }
}

TEST_F(Meca500Sim, MalformedArgumentsAreAnswered1003OverTheWire) {
  // GIVEN an activated, homed robot
  struct Case {
    const char* frame;
    bool motion_error;  // a queued command: the error state follows
  };
  const Case cases[] = {
      {"SyncCmdQueue(1e300)", false},
      {"SyncCmdQueue(nan)", false},
      {"SyncCmdQueue(-1)", false},
      {"SyncCmdQueue(2.5)", false},
      {"SyncCmdQueue(1,2)", false},
      {"SyncCmdQueue", false},
      {"SetEob(2)", false},
      {"GetJoints(1)", false},
      {"SetMonitoringInterval(inf)", false},
      {"SetCtrlPortMonitoring(x)", false},
      {"SetCheckpoint(1.5)", true},
      {"SetCheckpoint(0)", true},
      {"SetCheckpoint(8192)", true},
      {"MoveJoints(1,2,3)", true},
      {"MoveJointsVel(nan,0,0,0,0,0)", true},
      {"MoveJointsVel(0,0,0,0,0,1e400)", true},
      {"MoveJointsRel(0,0,,0,0,0)", true},
      {"SetJointVel(101)", true},
      {"SetVelTimeout(0)", true},
      {"Delay(-1)", true},
      {"SetBlending(abc)", true},
  };
  Link c(port_);
  c.until("[3000]");
  c.send("SetCtrlPortMonitoring(1)");
  c.send("ActivateRobot");
  c.send("Home");
  ASSERT_EQ(c.until("[2002]"), "[2002][Homing done.]");
  for (const Case& k : cases) {
    // WHEN it gets a malformed argument THEN [1003] quoting the frame, never a success reply
    c.send("-SyncCmdQueue(1)");
    ASSERT_EQ(c.until("[2097]"), "[2097][1]");
    c.send(k.frame);
    std::vector<std::string> seen;
    const std::string e = c.until("[1003]", 3.0, &seen);
    EXPECT_EQ(e.rfind("[1003][Argument error (", 0), 0u) << k.frame << ": " << e;
    EXPECT_NE(e.find(std::string("- Command: '") + k.frame + "'"), std::string::npos) << e;
    for (const std::string& f : seen) EXPECT_NE(f.rfind("[2097]", 0), 0u) << k.frame << " answered " << f;
    if (k.motion_error) {
      // AND a queued command puts the robot in error, which is reset for the next case
      EXPECT_EQ(c.until("[2007]"), "[2007][1,1,0,1,1,1,1]") << k.frame;
      c.send("ResetError");
      c.send("ResumeMotion");
      ASSERT_EQ(c.until("[2043]"), "[2043][Motion resumed.]");
    }
  }
  c.send("-SyncCmdQueue(4294967295)");
  EXPECT_EQ(c.until("[2097]"), "[2097][4294967295]");
}

TEST_F(Meca500Sim, TheFaultChannelChecksItsArguments) {
  // GIVEN an emulator with a fault channel and a served client
  start({"--fault-port", "0"});
  Link c(port_);
  c.until("[3000]");
  FaultLine fault(fault_port_);
  // WHEN fault commands come with bad arguments THEN each is an error naming what was expected
  EXPECT_EQ(fault.ask("delay abc"), "error: delay: expected a number of ms from 0 to 10000, found 'abc'");
  EXPECT_EQ(fault.ask("delay 1e300"), "error: delay: expected a number of ms from 0 to 10000, found '1e300'");
  EXPECT_EQ(fault.ask("delay nan"), "error: delay: expected a number of ms from 0 to 10000, found 'nan'");
  EXPECT_EQ(fault.ask("delay -5"), "error: delay: expected a number of ms from 0 to 10000, found '-5'");
  EXPECT_EQ(fault.ask("delay"), "error: delay: expected a number of ms from 0 to 10000, found ''");
  EXPECT_EQ(fault.ask("stick 7"), "error: stick: expected a joint 1 to 6 or none, found '7'");
  EXPECT_EQ(fault.ask("stick 1.5"), "error: stick: expected a joint 1 to 6 or none, found '1.5'");
  EXPECT_EQ(fault.ask("freeze maybe"), "error: freeze: expected on or off, found 'maybe'");
  EXPECT_EQ(fault.ask("drop now"), "error: drop: takes no argument, found 'now'");
  EXPECT_EQ(fault.ask("explode").rfind("error: unknown fault command 'explode'; expected drop | delay MS", 0), 0u);
  // AND none of them changed anything: the client is still served, without delay
  c.send("-SyncCmdQueue(3)");
  EXPECT_EQ(c.until("[2097]", 0.5), "[2097][3]");
  // AND good ones are taken (a CR before the newline is tolerated)
  EXPECT_EQ(fault.ask("stick 2\r"), "ok");
  EXPECT_EQ(fault.ask("error"), "ok");
  EXPECT_EQ(c.until("[3005]").rfind("[3005][", 0), 0u);
  EXPECT_EQ(fault.ask("drop"), "ok");
  EXPECT_TRUE(c.closed());
}

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// Polls the journal until its last line is `want` (it is written as the frames arrive).
bool journal_ends_with(const std::string& path, const std::string& want) {
  for (int i = 0; i < 150; ++i) {
    const auto l = lines_of(path);
    if (!l.empty() && l.back() == want) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

TEST_F(Meca500Sim, TheJournalHoldsEveryFrameAsItArrivesWithTheConnection) {
  // GIVEN an emulator with a journal
  const std::string path = ::testing::TempDir() + "meca500_journal_" + std::to_string(getpid()) + ".txt";
  std::filesystem::remove(path);
  start({"--journal", path});
  {
    // WHEN a client connects, sends frames (one split, one with a control byte) and stays
    Link c(port_);
    c.until("[3000]");
    EXPECT_TRUE(journal_ends_with(path, "1 connected"));
    c.send_raw(std::string(1, '\0'));  // empty: not journalled
    c.send("MoveJointsVel(0,0,0,0,0,0)", 5);
    // THEN the last line is that frame, before any reply is read and while the client is up
    EXPECT_TRUE(journal_ends_with(path, "1 MoveJointsVel(0,0,0,0,0,0)"));
    c.send("LogTrace(a\x1b[33mb)\n");
    EXPECT_TRUE(journal_ends_with(path, "1 LogTrace(a\\x1B[33mb)")) << "control bytes escaped";
    {
      Link refused(port_);
      EXPECT_EQ(refused.until("[300"), "[3001][Another user is already connected, closing connection.]");
    }
  }
  // AND the client going and the next one coming are lines of their own, numbered on
  EXPECT_TRUE(journal_ends_with(path, "1 disconnected"));
  {
    // AND a client that dies right after its last commands (reset, as a killed process's
    // connection with unread data) still has them journalled, in order, before it went
    Link next(port_);
    next.until("[3000]");
    next.send("-SyncCmdQueue(9)");
    next.until("[2097]");
    EXPECT_TRUE(journal_ends_with(path, "2 -SyncCmdQueue(9)"));
    next.send_raw(std::string("MoveJointsVel(0,0,0,0,0,0)") + '\0' + "PauseMotion" + '\0');
    next.reset();
  }
  EXPECT_TRUE(journal_ends_with(path, "2 disconnected"));
  EXPECT_EQ(lines_of(path), (std::vector<std::string>{"1 connected", "1 MoveJointsVel(0,0,0,0,0,0)", "1 LogTrace(a\\x1B[33mb)",
                                                      "1 disconnected", "2 connected", "2 -SyncCmdQueue(9)",
                                                      "2 MoveJointsVel(0,0,0,0,0,0)", "2 PauseMotion", "2 disconnected"}))
      << "the refused connection is not a control client";
  std::filesystem::remove(path);
}

TEST(Meca500SimTool, RefusesBadFaultPortsAndAnUnwritableJournal) {
  const std::string bin = pcnl::testing::bin_dir() + "/meca500-sim";
  for (const char* bad : {"1e300", "70000", "-1", "1.5", "nan"}) {
    const auto r = pcnl::testing::run_shell(bin + " --port 0 --fault-port " + bad);
    EXPECT_EQ(r.status, 2) << bad << ": " << r.out;
    EXPECT_NE(r.out.find("--fault-port"), std::string::npos) << r.out;
  }
  const auto j = pcnl::testing::run_shell(bin + " --port 0 --journal /nonexistent-dir/journal.txt");
  EXPECT_EQ(j.status, 1) << j.out;
  EXPECT_NE(j.out.find("--journal /nonexistent-dir/journal.txt: cannot open"), std::string::npos) << j.out;
}

}  // namespace
