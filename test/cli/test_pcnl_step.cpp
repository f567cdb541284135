// pcnl-step as a user runs it in batch mode, against a fake pcnld in this process: a real
// hal::ControlSocket served on a thread by a scripted state machine. step and wait, a refusal
// (exit 1, the rest not run), a typo rejected before any round trip, a malformed status reply, an
// unreachable socket (exit 3), a daemon that hangs up or never answers (exit 3, no hang); the
// interactive console completing `sim` actions; a kept connection pcnld closed for idleness.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "hal/control/control_socket.hpp"
#include "src/control/command.hpp"
#include "test/support/process.hpp"
#include "tools/pcnl-step/connection.hpp"

namespace {

using pcnl::testing::ToolRun;
namespace control = pcnl::control;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

/// The controller, as far as pcnl-step can tell: Setup/Ready -step-> Approach, which moves on by
/// itself to AwaitIncision after three status polls; step from there needs the enable pedal.
class FakeDaemon {
 public:
  std::atomic<bool> pedal{true};
  std::atomic<bool> malformed{false};

  explicit FakeDaemon(const std::string& name, double idle_timeout_s = 60) : path_(::testing::TempDir() + "/" + name) {
    std::string err;
    ok_ = socket_.open({path_, static_cast<gid_t>(-1), 0660, idle_timeout_s}, err);
    EXPECT_TRUE(ok_) << err;
    thread_ = std::thread([this] {
      while (!stop_) socket_.poll([this](const control::Command& c, const pcnl::hal::Peer&) { return answer(c); }, 10);
    });
  }
  ~FakeDaemon() {
    stop_ = true;
    thread_.join();
  }
  const std::string& path() const { return path_; }

 private:
  static constexpr const char* kStates[] = {"Setup/Ready", "Procedure/Incision/Approach", "Procedure/Incision/AwaitIncision",
                                            "Procedure/Navigation/Teleop"};

  std::string why_not() const {
    if (state_ == 1) return "the tip is still approaching the entry";
    if (state_ == 2 && !pedal) return "the enable pedal is not pressed";
    if (state_ == 3) return "the navigation target is not reached";
    return "";
  }

  std::string status_json() {
    if (state_ == 1 && ++polls_ >= 3) state_ = 2;
    if (malformed) return R"(ok {"state":"Setup/Ready","mode":"idle" "phase":"setup"})";
    char buf[1024];
    std::snprintf(
        buf, sizeof buf,
        R"(ok {"state":"%s","mode":"%s","phase":"%s","why_not":"%s","next_step":"","latched":[%s],"trips":0,"t_s":12.345,)"
        R"("ticks":12345,"puncture_mode":"autonomous","selected_path":%d,"recording":false,"completed":0,)"
        R"("devices":{"haptic":{"lifecycle":"active","read":"ok","age_ms":0.9,"error":"","clutch":false},)"
        R"("arm":{"lifecycle":"active","read":"ok","age_ms":4.1,"error":""},)"
        R"("safety_node":{"lifecycle":"active","read":"ok","age_ms":2.0,"error":"","estop_ok":true,"pedal":%s}},)"
        R"("live":{"tip_error_mm":0.12,"rcm_deviation_mm":0.01,"guidance_force_n":1.2,"depth_mm":40.1,"path_deviation_mm":null},)"
        R"("loop":{"overruns":0,"tick_us_max":12.5,"log_dropped":0}})",
        kStates[state_], state_ == 3 ? "teleop" : "hold", state_ == 0 ? "setup" : "incision", why_not().c_str(),
        pedal ? "" : R"("pedal_enable")", path_index_, pedal ? "true" : "false");
    return buf;
  }

  std::string answer(const control::Command& c) {
    switch (c.kind) {
      case control::CommandKind::status: return status_json();
      case control::CommandKind::step:
        if (!why_not().empty()) return "refused: step: " + why_not();
        ++state_;
        polls_ = 0;
        return std::string("ok step: ") + kStates[state_];
      case control::CommandKind::select_path: path_index_ = c.arg; return "ok select-path: " + std::to_string(c.arg);
      default: return std::string("ok ") + control::name(c.kind);
    }
  }

  std::string path_;
  pcnl::hal::ControlSocket socket_;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  int state_ = 0, polls_ = 0, path_index_ = 68;  // the serving thread's alone
};

/// A listening socket that is never served (connect succeeds, no reply ever comes), or that
/// accepts each connection and closes it at once.
class RudeDaemon {
 public:
  RudeDaemon(const std::string& name, bool hang_up) : path_(::testing::TempDir() + "/" + name) {
    unlink(path_.c_str());
    fd_ = socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path_.c_str(), sizeof a.sun_path - 1);
    EXPECT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(listen(fd_, 4), 0);
    if (!hang_up) return;
    thread_ = std::thread([this] {
      while (!stop_) {
        pollfd p{fd_, POLLIN, 0};
        if (poll(&p, 1, 10) == 1) {
          const int c = accept(fd_, nullptr, nullptr);
          if (c >= 0) close(c);
        }
      }
    });
  }
  ~RudeDaemon() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    close(fd_);
    unlink(path_.c_str());
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

ToolRun step(const std::string& args, const std::string& stdin_text = "") {
  return pcnl::testing::run_tool("pcnl-step", args, stdin_text);
}

TEST(PcnlStep, StepWaitStepInOneBatch) {
  FakeDaemon d("step-ok.sock");
  const ToolRun r = step("--socket " + d.path() + " step \"wait AwaitIncision 30\" step");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Incision/Approach\n")) << r.out;
  EXPECT_TRUE(has(r.out, "ok wait: Procedure/Incision/AwaitIncision after ")) << r.out;
  EXPECT_TRUE(has(r.out, "ok step: Procedure/Navigation/Teleop\n")) << r.out;
}

TEST(PcnlStep, ARefusalStopsTheBatchUnlessKeepGoing) {
  FakeDaemon d("step-refused.sock");
  d.pedal = false;
  const ToolRun r = step("--socket " + d.path() + " step 'wait AwaitIncision 30' step status");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "refused: step: the enable pedal is not pressed\n")) << r.out;
  EXPECT_TRUE(has(r.out, "pcnl-step: stopped at command 3 ('step'); 1 was not run")) << r.out;
  EXPECT_FALSE(has(r.out, "next step")) << "status was not run";
  const ToolRun k = step("--socket " + d.path() + " --keep-going step status");
  EXPECT_EQ(k.status, 1) << k.out;
  EXPECT_TRUE(has(k.out, "next step  >>> BLOCKED: the enable pedal is not pressed <<<")) << k.out;
  EXPECT_TRUE(has(k.out, "latched    pedal_enable")) << k.out;
  EXPECT_TRUE(has(k.out, "safety_node  active     ok         2.0  -      e-stop ok, pedal released")) << k.out;
}

TEST(PcnlStep, ATypoIsRejectedWithoutTalkingToTheDaemon) {
  // No daemon at this path: a round trip would end in exit 3, not 1.
  const ToolRun r = step("--socket " + ::testing::TempDir() + "/nobody-here.sock stpe");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out, "error: unknown command 'stpe'; expected one of: status, step")) << r.out;
  const ToolRun p = step("--socket " + ::testing::TempDir() + "/nobody-here.sock 'select-path x'");
  EXPECT_EQ(p.status, 1);
  EXPECT_TRUE(has(p.out, "error: select-path: expected an index from 0 to 99999, found 'x'")) << p.out;
}

TEST(PcnlStep, AnUnreachableDaemonIsExit3WithThePathAndWhatToCheck) {
  const std::string path = ::testing::TempDir() + "/nobody-here.sock";
  const ToolRun r = step("--socket " + path + " step");
  EXPECT_EQ(r.status, 3) << r.out;
  EXPECT_TRUE(has(r.out, "cannot connect to pcnld at " + path + ": No such file or directory")) << r.out;
  EXPECT_TRUE(has(r.out, "check that pcnld is running and that this user is in the socket's group")) << r.out;
}

TEST(PcnlStep, AMalformedStatusReplyIsNamed) {
  FakeDaemon d("step-malformed.sock");
  d.malformed = true;
  const ToolRun r = step("--socket " + d.path() + " status");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(
      has(r.out, "error: malformed status reply: JSON column 38: expected ',' or '}' after the value of \"mode\", found '\"'"))
      << r.out;
  const ToolRun w = step("--socket " + d.path() + " 'wait Teleop 30'");
  EXPECT_EQ(w.status, 1) << w.out;
  EXPECT_TRUE(has(w.out, "error: malformed status reply")) << w.out;
}

TEST(PcnlStep, WaitTimesOutWithTheLastStateAndWhyNot) {
  FakeDaemon d("step-wait.sock");
  d.pedal = false;
  const ToolRun r = step("--socket " + d.path() + " step 'wait Teleop 0.3'");
  EXPECT_EQ(r.status, 1) << r.out;
  EXPECT_TRUE(has(r.out,
                  "error: wait: 'Teleop' not reached within 0.3 s; last state Procedure/Incision/AwaitIncision, "
                  "next step blocked: the enable pedal is not pressed"))
      << r.out;
}

TEST(PcnlStep, CommandsFromStdinAndRawReplies) {
  FakeDaemon d("step-stdin.sock");
  const ToolRun r = step("--socket " + d.path(), "# a procedure script\\n\\nselect-path 3\\n  step\\nstatus\\n");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "ok select-path: 3\nok step: Procedure/Incision/Approach\nstate      Procedure/Incision/Approach\n"))
      << r.out;
  EXPECT_TRUE(has(r.out, "path       3 selected")) << r.out;
  const ToolRun j = step("--socket " + d.path() + " --json status");
  EXPECT_EQ(j.status, 0) << j.out;
  EXPECT_EQ(j.out.rfind("ok {\"state\":\"Procedure/Incision/", 0), 0u) << j.out;
}

TEST(PcnlStep, WatchPrintsLiveLinesForItsDuration) {
  FakeDaemon d("step-watch.sock");
  const ToolRun r = step("--socket " + d.path() + " 'watch 0.5'");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(
      has(r.out, "t 12.345 s  Setup/Ready  tip 0.12 mm  RCM 0.01 mm  force 1.20 N  depth 40.1 mm  path dev - mm  | step ready\n"))
      << r.out;
  int samples = 0;
  for (std::size_t at = 0; (at = r.out.find("| step ready\n", at)) != std::string::npos; ++at) ++samples;
  EXPECT_GE(samples, 1);
  EXPECT_LE(samples, 3) << "one sample per 0.2 s (at 0, 0.2 and 0.4 s), however fast the daemon answers:\n" << r.out;
  const ToolRun forever = step("--socket " + d.path() + " watch");
  EXPECT_EQ(forever.status, 1) << "no terminal to press Enter on: " << forever.out;
  EXPECT_TRUE(has(forever.out, "error: watch: give a duration (watch SECONDS)")) << forever.out;
}

TEST(PcnlStep, ADaemonThatHangsUpOrNeverAnswersIsExit3WithoutAHang) {
  RudeDaemon rude("step-rude.sock", true);
  const ToolRun r = step("--socket " + rude.path() + " --timeout 20 step");
  EXPECT_EQ(r.status, 3) << r.out;
  EXPECT_TRUE(has(r.out, "pcnld closed the connection on " + rude.path() + " before replying to 'step'")) << r.out;
  RudeDaemon silent("step-silent.sock", false);
  const ToolRun s = step("--socket " + silent.path() + " --timeout 0.5 status step");
  EXPECT_EQ(s.status, 3) << s.out;
  EXPECT_TRUE(has(s.out, "no reply from pcnld on " + silent.path() + " to 'status' within 0.5 s; disconnected")) << s.out;
}

TEST(PcnlStep, UsageErrorsAreExit2AndHelpHasExamples) {
  EXPECT_EQ(step("--timeout soon status").status, 2);
  EXPECT_EQ(step("--timeout 0 status").status, 2);
  const ToolRun bogus = step("--bogus status");
  EXPECT_EQ(bogus.status, 2);
  EXPECT_TRUE(has(bogus.out, "unknown option --bogus")) << bogus.out;
  const ToolRun h = step("--help");
  EXPECT_EQ(h.status, 0);
  EXPECT_TRUE(has(h.out, "pcnl-step --socket out/pcnld.sock step \"wait AwaitIncision 30\" step")) << h.out;
}

/// pcnl-step on a pseudo-terminal, as an operator at a console would run it.
class Terminal {
 public:
  Terminal(const std::string& socket, const std::string& home) {
    master_ = posix_openpt(O_RDWR | O_NOCTTY);
    if (master_ < 0 || grantpt(master_) != 0 || unlockpt(master_) != 0) return;
    const std::string slave = ptsname(master_);
    const std::string bin = pcnl::testing::bin_dir() + "/pcnl-step";
    pid_ = fork();
    if (pid_ == 0) {
      setsid();
      const int fd = open(slave.c_str(), O_RDWR);
      if (fd < 0) _exit(126);
      dup2(fd, 0), dup2(fd, 1), dup2(fd, 2);
      setenv("HOME", home.c_str(), 1);
      setenv("TERM", "dumb", 1);
      execl(bin.c_str(), bin.c_str(), "--socket", socket.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
  }
  ~Terminal() {
    if (pid_ > 0 && exit_status() < 0) kill(pid_, SIGKILL), waitpid(pid_, nullptr, 0);
    if (master_ >= 0) close(master_);
  }
  void type(const std::string& keys) { EXPECT_EQ(write(master_, keys.data(), keys.size()), static_cast<ssize_t>(keys.size())); }
  /// Reads until `text` has appeared since the last call (or 20 s); true when it did.
  bool expect(const std::string& text) {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20)) {
      const auto at = seen_.find(text);
      if (at != std::string::npos) return seen_.erase(0, at + text.size()), true;
      pollfd p{master_, POLLIN, 0};
      if (poll(&p, 1, 50) != 1) continue;
      char b[1024];
      const ssize_t n = read(master_, b, sizeof b);
      if (n <= 0) break;
      seen_.append(b, static_cast<std::size_t>(n));
      all_.append(b, static_cast<std::size_t>(n));
    }
    return false;
  }
  /// The exit status once it has ended (waits up to 20 s), else -1.
  int exit_status() {
    for (int i = 0; i < 400 && status_ < 0; ++i) {
      int st = 0;
      if (waitpid(pid_, &st, WNOHANG) == pid_) status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128;
      else usleep(50000);
    }
    return status_;
  }
  const std::string& transcript() const { return all_; }

 private:
  int master_ = -1;
  pid_t pid_ = -1;
  int status_ = -1;
  std::string seen_, all_;
};

TEST(PcnlStep, TheInteractiveConsoleShowsTheStateInThePromptAndKeepsHistory) {
  FakeDaemon d("step-tty.sock");
  const std::string home = ::testing::TempDir() + "/pcnl-step-home";
  mkdir(home.c_str(), 0700);
  std::remove((home + "/.pcnl_history").c_str());
  Terminal t(d.path(), home);
  ASSERT_TRUE(t.expect("pcnl [Setup/Ready]> ")) << t.transcript();
  t.type("stpe\n");
  ASSERT_TRUE(t.expect("error: unknown command 'stpe'")) << t.transcript();
  t.type("st\t\t");  // two candidates: status, step
  ASSERT_TRUE(t.expect("status")) << t.transcript();
  t.type("ep\n");
  ASSERT_TRUE(t.expect("ok step: Procedure/Incision/Approach")) << t.transcript();
  ASSERT_TRUE(t.expect("pcnl [Procedure/Incision/Approach]> ")) << t.transcript();
  t.type("wait Await 30\n");
  ASSERT_TRUE(t.expect("ok wait: Procedure/Incision/AwaitIncision")) << t.transcript();
  ASSERT_TRUE(t.expect("pcnl [Procedure/Incision/AwaitIncision]> ")) << t.transcript();
  t.type("rec\tsta\t\n");  // record start, completed word by word
  ASSERT_TRUE(t.expect("ok record start")) << t.transcript();
  ASSERT_TRUE(t.expect("pcnl [Procedure/Incision/AwaitIncision]> ")) << t.transcript();
  t.type("si\tped\trel\t\n");  // sim pedal release: the words from the simulated world's actions
  ASSERT_TRUE(t.expect("ok sim")) << t.transcript();
  // Keys typed while a command runs meet the terminal in its normal mode, where Ctrl-D is
  // the end of input rather than a key for readline: wait for the prompt, as an operator would.
  ASSERT_TRUE(t.expect("pcnl [Procedure/Incision/AwaitIncision]> ")) << t.transcript();
  t.type("\x04");  // Ctrl-D
  EXPECT_EQ(t.exit_status(), 0) << t.transcript();
  std::ifstream in(home + "/.pcnl_history");
  std::stringstream hist;
  hist << in.rdbuf();
  EXPECT_TRUE(has(hist.str(), "stpe\nstep\nwait Await 30\nrecord start")) << hist.str();
  EXPECT_TRUE(has(hist.str(), "\nsim pedal release")) << hist.str();
}

TEST(PcnlStep, AConnectionPcnldClosedForIdlenessIsSaidAndTheNextCommandGoesOverANewOne) {
  // GIVEN a client whose kept connection pcnld closes after 0.3 s without a command
  FakeDaemon d("step-idle.sock", 0.3);
  pcnl::step::SocketClient link(d.path(), 5, 5);
  const pcnl::step::Exchange first = link.request("status");
  ASSERT_EQ(first.delivery, pcnl::step::Delivery::replied) << first.problem;
  EXPECT_TRUE(first.notice.empty()) << first.notice;
  // WHEN the operator steps after a pause well past that
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const pcnl::step::Exchange x = link.request("step");
  // THEN the step went through on a new connection, and the parting line is there to show
  ASSERT_EQ(x.delivery, pcnl::step::Delivery::replied) << x.problem;
  EXPECT_EQ(x.reply, "ok step: Procedure/Incision/Approach");
  EXPECT_EQ(x.notice, "error: closed: no command for 0.3 s (control.idle_timeout_s); reconnect to go on");
}

}  // namespace
