// meca500-sim over loopback, byte for byte as a client sees it: the connect transcript of the
// reference client (spec §4) with commands split at odd offsets and several per write, activation
// and homing, a move to a checkpoint, SyncCmdQueue before a get, an error and its reset, the
// second client refused, a dropped client pausing motion; and the tool's own refusals.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/support/process.hpp"

namespace {

using pcnl::testing::ChildProcess;

class Link {
 public:
  explicit Link(int port) {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    ok_ = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Link() { close(fd_); }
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
  void SetUp() override {
    sim_ = std::make_unique<ChildProcess>(std::vector<std::string>{pcnl::testing::bin_dir() + "/meca500-sim", "--port", "0",
                                                                   "--interval-s", "0.01", "--homing-s", "0.1"});
    const std::string l = sim_->read_line();
    ASSERT_EQ(l.rfind("port ", 0), 0u) << "meca500-sim did not start: '" << l << "'";
    port_ = std::stoi(l.substr(5));
  }
  std::unique_ptr<ChildProcess> sim_;
  int port_ = 0;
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

}  // namespace
