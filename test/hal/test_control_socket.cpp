// The control socket: the command grammar, replies over a real Unix socket, the file's mode,
// a stale socket replaced and a regular file refused, and an unauthorised peer refused before
// anything it sends is read; nobody locks it out (idle clients closed, the longest idle evicted
// for a newcomer, observers in slots of their own and read-only); the loop's mailbox never runs
// a command it cancelled.
#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "hal/control/command_mailbox.hpp"
#include "hal/control/control_socket.hpp"
#include "hal/control/sim_command.hpp"
#include "hal/world.hpp"
#include "src/control/command.hpp"
#include "test/support/unix_socket.hpp"

namespace pcnl {
namespace {

using control::CommandKind;
using control::parse_command;

TEST(ControlCommand, ParsesEveryCommand) {
  const std::pair<const char*, CommandKind> ok[] = {{"status", CommandKind::status},
                                                    {"step", CommandKind::step},
                                                    {"  hold  ", CommandKind::hold},
                                                    {"resume\r", CommandKind::resume},
                                                    {"abort", CommandKind::abort},
                                                    {"estop", CommandKind::estop},
                                                    {"reset", CommandKind::reset},
                                                    {"record start", CommandKind::record_start},
                                                    {"record stop", CommandKind::record_stop}};
  for (const auto& [line, kind] : ok) {
    const control::Parsed p = parse_command(line);
    EXPECT_TRUE(p.ok) << line << ": " << p.error.data();
    EXPECT_EQ(p.command.kind, kind) << line;
  }
  const control::Parsed s = parse_command("select-path 12");
  ASSERT_TRUE(s.ok);
  EXPECT_EQ(s.command.kind, CommandKind::select_path);
  EXPECT_EQ(s.command.arg, 12);
}

TEST(ControlCommand, EveryBadLineGetsAnErrorThatSaysWhatWasExpected) {
  const std::pair<std::string, const char*> bad[] = {
      {"", "error: empty command; expected one of: status, step"},
      {"jump", "error: unknown command 'jump'; expected one of:"},
      {"step 2", "error: 'step' takes no argument, found '2'"},
      {"select-path", "error: 'select-path' needs the candidate index"},
      {"select-path -1", "error: select-path: expected an index from 0 to 99999, found '-1'"},
      {"select-path 3 4", "error: 'select-path' takes one argument, found '4' too"},
      {"record pause", "error: record: expected 'start' or 'stop', found 'pause'"},
      {"st\x01"
       "ep",
       "error: byte 0x01 at column 3; expected printable ASCII"},
      {std::string("st\xC3\xA9p"), "error: byte 0xC3 at column 3"},
      {std::string(200, 'a'), "error: line of 200 characters; expected at most 128"},
  };
  for (const auto& [line, expect] : bad) {
    const control::Parsed p = parse_command(line);
    EXPECT_FALSE(p.ok) << line;
    EXPECT_NE(std::string(p.error.data()).find(expect), std::string::npos) << "got: " << p.error.data();
  }
}

TEST(ControlCommand, SimTakesTheActionTextAsTypedForTheWorldToJudge) {
  const std::pair<const char*, const char*> ok[] = {{"sim pedal release", "pedal release"},
                                                    {"  sim   can-silence\ton  ", "can-silence on"},
                                                    {"sim drop-arm", "drop-arm"},
                                                    {"sim restore-arm now please", "restore-arm now please"}};
  for (const auto& [line, text] : ok) {
    const control::Parsed p = parse_command(line);
    ASSERT_TRUE(p.ok) << line << ": " << p.error.data();
    EXPECT_EQ(p.command.kind, CommandKind::sim);
    EXPECT_STREQ(p.command.text.data(), text) << line;
  }
  const control::Parsed none = parse_command("sim");
  EXPECT_FALSE(none.ok);
  EXPECT_NE(std::string(none.error.data()).find("error: 'sim' needs an action"), std::string::npos) << none.error.data();
  const control::Parsed longer = parse_command("sim " + std::string(40, 'a') + " " + std::string(40, 'b'));
  EXPECT_FALSE(longer.ok);
  EXPECT_NE(std::string(longer.error.data()).find("at most 63 characters"), std::string::npos) << longer.error.data();
}

/// A world that knows one action and remembers what it was asked.
struct PractiseWorld final : hal::World {
  std::string asked;
  void set_reference(const hal::RouteReference&) noexcept override {}
  void step(const hal::OperatorCue&) noexcept override {}
  void settle() noexcept override {}
  hal::WorldStatus act(std::string_view a) override {
    asked = a;
    return a == "replug-haptic" ? hal::WorldStatus::ok : hal::WorldStatus::unknown;
  }
};

TEST(ControlCommand, LoadPlanTakesOneFileNameAsTyped) {
  const std::string name = "/var/lib/pcnl/plans/" + std::string(80, 'p') + ".toml";  // a long one fits
  const control::Parsed p = parse_command("load-plan   " + name + "  ");
  ASSERT_TRUE(p.ok) << p.error.data();
  EXPECT_EQ(p.command.kind, CommandKind::load_plan);
  EXPECT_EQ(std::string(p.command.text.data()), name);
  EXPECT_STREQ(control::name(CommandKind::load_plan), "load-plan");
  const std::pair<const char*, const char*> bad[] = {
      {"load-plan", "error: 'load-plan' needs a path file"},
      {"load-plan a.toml b.toml", "error: 'load-plan' takes one file name (without spaces), found 'b.toml' too"},
  };
  for (const auto& [line, expect] : bad) {
    const control::Parsed q = parse_command(line);
    EXPECT_FALSE(q.ok) << line;
    EXPECT_NE(std::string(q.error.data()).find(expect), std::string::npos) << "got: " << q.error.data();
  }
}

TEST(SimCommand, PassesTheActionToTheWorldAndSaysWhatHappened) {
  // GIVEN a simulated world that knows an action this code has never heard of
  PractiseWorld w;
  char out[512];
  // WHEN the console's sim command names it, THEN the world acts and the reply says ok
  EXPECT_TRUE(hal::simulate(w, "replug-haptic", out, sizeof out));
  EXPECT_EQ(w.asked, "replug-haptic");
  EXPECT_STREQ(out, "ok sim replug-haptic");
  // AND an action the world does not know gets an error listing those it accepts
  EXPECT_FALSE(hal::simulate(w, "pedal stamp", out, sizeof out));
  EXPECT_EQ(std::string(out), std::string("error: sim pedal stamp: unknown action; expected one of: ") + hal::kWorldActions);
}

TEST(SimCommand, ABoxWithRealDevicesRefusesEverySimCommand) {
  hal::NullWorld real;
  char out[512];
  for (const char* a : {"pedal press", "estop release", "drop-arm"}) {
    EXPECT_FALSE(hal::simulate(real, a, out, sizeof out)) << a;
    EXPECT_EQ(std::string(out),
              std::string("error: sim ") + a + ": refused: this box has real devices; sim commands act only on a simulated box");
  }
}

int connect_to(const std::string& path) { return pcnl::testing::connect_unix(path); }

/// Serves until `lines` reply lines arrived on fd (or 5 s), and returns them.
std::vector<std::string> exchange(hal::ControlSocket& s, int fd, const std::string& send, std::size_t lines,
                                  std::vector<control::Command>* seen) {
  if (!send.empty()) {
    EXPECT_EQ(write(fd, send.data(), send.size()), static_cast<ssize_t>(send.size()));
  }
  std::string got;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::string> out;
  while (out.size() < lines && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    s.poll(
        [&](const control::Command& c, const hal::Peer&) {
          if (seen) seen->push_back(c);
          return std::string("ok ") + control::name(c.kind);
        },
        10);
    char b[512];
    const ssize_t n = recv(fd, b, sizeof b, MSG_DONTWAIT);
    if (n > 0) got.append(b, static_cast<std::size_t>(n));
    std::size_t nl;
    while ((nl = got.find('\n')) != std::string::npos) {
      out.push_back(got.substr(0, nl));
      got.erase(0, nl + 1);
    }
  }
  return out;
}

TEST(ControlSocket, RepliesLineByLineAndBadLinesChangeNothing) {
  const std::string path = ::testing::TempDir() + "/pcnld-test.sock";
  hal::ControlSocket s;
  std::string err;
  ASSERT_TRUE(s.open({path, static_cast<gid_t>(-1), 0660}, err)) << err;
  struct stat st {};
  ASSERT_EQ(stat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  const int fd = connect_to(path);
  ASSERT_GE(fd, 0);
  std::vector<control::Command> seen;
  const auto r = exchange(s, fd, "status\nstep\nbogus\nselect-path x\nselect-path 2\n", 5, &seen);
  ASSERT_EQ(r.size(), 5u);
  EXPECT_EQ(r[0], "ok status");
  EXPECT_EQ(r[1], "ok step");
  EXPECT_NE(r[2].find("error: unknown command 'bogus'"), std::string::npos) << r[2];
  EXPECT_NE(r[3].find("error: select-path: expected an index"), std::string::npos) << r[3];
  EXPECT_EQ(r[4], "ok select-path");
  ASSERT_EQ(seen.size(), 3u) << "the bad lines never reached the controller";
  EXPECT_EQ(seen[2].arg, 2);
  // An over-long line is refused whole, and the next line is read normally.
  const auto r2 = exchange(s, fd, std::string(300, 'x') + "\nhold\n", 2, nullptr);
  ASSERT_EQ(r2.size(), 2u);
  EXPECT_NE(r2[0].find("error: line longer than 128 characters"), std::string::npos);
  EXPECT_EQ(r2[1], "ok hold");
  ::close(fd);
  s.close();
  EXPECT_NE(stat(path.c_str(), &st), 0) << "the socket file is removed on close";
}

/// A socket opened on a fresh path of the test's temporary directory.
void open_at(hal::ControlSocket& s, const std::string& name, double idle_timeout_s) {
  std::string err;
  hal::ControlSocketConfig cfg{::testing::TempDir() + "/" + name, static_cast<gid_t>(-1), 0660, idle_timeout_s};
  ASSERT_TRUE(s.open(cfg, err)) << err;
}

/// Everything fd received until it was closed (or 5 s), serving s meanwhile.
std::string read_until_closed(hal::ControlSocket& s, int fd) {
  std::string got;
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    s.poll([](const control::Command&, const hal::Peer&) { return std::string("ok"); }, 10);
    char b[512];
    const ssize_t n = recv(fd, b, sizeof b, MSG_DONTWAIT);
    if (n == 0) return got;
    if (n > 0) got.append(b, static_cast<std::size_t>(n));
  }
  return got + "(still open after 5 s)";
}

TEST(ControlSocket, AClientThatSendsNothingForTheIdleTimeoutIsToldAndClosed) {
  // GIVEN a socket whose idle timeout is 1.5 s, one silent client and one that sends a line every 0.1 s
  hal::ControlSocket s;
  open_at(s, "pcnld-idle.sock", 1.5);
  const int idle = connect_to(s.path()), busy = connect_to(s.path());
  ASSERT_GE(idle, 0);
  ASSERT_GE(busy, 0);
  // WHEN 3 s pass
  std::size_t replies = 0;
  std::string idle_got;
  bool idle_closed = false;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 30; ++k) {
    replies += exchange(s, busy, "status\n", 1, nullptr).size();
    char b[512];
    const ssize_t n = recv(idle, b, sizeof b, MSG_DONTWAIT);
    if (n > 0) idle_got.append(b, static_cast<std::size_t>(n));
    idle_closed |= n == 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (!idle_closed) idle_got += read_until_closed(s, idle);
  // THEN the silent one was told why and closed; the other was answered every time
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(1500));
  EXPECT_NE(idle_got.find("error: closed: no command for 1.5 s (control.idle_timeout_s); reconnect to go on"), std::string::npos)
      << idle_got;
  EXPECT_EQ(replies, 30u) << "the client that kept talking stayed";
  EXPECT_EQ(s.connected(), 1);
  ::close(idle);
  ::close(busy);
}

TEST(ControlSocket, ANewOperatorEvictsTheOperatorIdleLongestWhoIsToldWhy) {
  // GIVEN every operator slot taken by clients that each sent a line, the first one longest ago
  hal::ControlSocket s;
  open_at(s, "pcnld-evict.sock", 60);
  std::vector<int> ops;
  for (int i = 0; i < hal::ControlSocket::kMaxOperators; ++i) {
    ops.push_back(connect_to(s.path()));
    ASSERT_EQ(exchange(s, ops.back(), "status\n", 1, nullptr), std::vector<std::string>{"ok status"}) << i;
  }
  ASSERT_EQ(s.operators(), hal::ControlSocket::kMaxOperators);
  // WHEN one more operator connects and sends a command
  const int late = connect_to(s.path());
  ASSERT_GE(late, 0);
  const auto r = exchange(s, late, "step\n", 1, nullptr);
  // THEN it is answered, the oldest is told why and closed, and the others still work
  EXPECT_EQ(r, std::vector<std::string>{"ok step"});
  const std::string first = read_until_closed(s, ops[0]);
  EXPECT_NE(first.find("error: closed: idle for"), std::string::npos) << first;
  EXPECT_NE(first.find("the longest of the 8 operators, and a new connection needed the slot"), std::string::npos) << first;
  for (std::size_t i = 1; i < ops.size(); ++i)
    EXPECT_EQ(exchange(s, ops[i], "hold\n", 1, nullptr), std::vector<std::string>{"ok hold"}) << i;
  EXPECT_EQ(s.operators(), hal::ControlSocket::kMaxOperators);
  for (int fd : ops) ::close(fd);
  ::close(late);
}

TEST(ControlSocket, ConnectionsThatNeverSpeakCannotLockAnOperatorOut) {
  // GIVEN twenty connections that connect and send nothing (the old limit was eight)
  hal::ControlSocket s;
  open_at(s, "pcnld-silent.sock", 60);
  std::vector<int> silent;
  for (int i = 0; i < 20; ++i) {
    silent.push_back(connect_to(s.path()));
    s.poll([](const control::Command&, const hal::Peer&) { return std::string("ok"); }, 10);
  }
  // WHEN an operator connects
  const int op = connect_to(s.path());
  ASSERT_GE(op, 0);
  // THEN it is served, and the silent ones were evicted oldest first, each told why
  EXPECT_EQ(exchange(s, op, "status\n", 1, nullptr), std::vector<std::string>{"ok status"});
  const std::string oldest = read_until_closed(s, silent[0]);
  EXPECT_NE(oldest.find("the longest of the 4 connections without a first line"), std::string::npos) << oldest;
  EXPECT_LE(s.connected(), hal::ControlSocket::kMaxNew + 1);
  for (int fd : silent) ::close(fd);
  ::close(op);
}

TEST(ControlSocket, ObserversHaveTheirOwnSlotsAndMaySendOnlyStatusAndEstop) {
  // GIVEN every operator slot taken
  hal::ControlSocket s;
  open_at(s, "pcnld-observe.sock", 60);
  std::vector<int> ops, obs;
  for (int i = 0; i < hal::ControlSocket::kMaxOperators; ++i) {
    ops.push_back(connect_to(s.path()));
    ASSERT_EQ(exchange(s, ops.back(), "status\n", 1, nullptr).size(), 1u);
  }
  // WHEN as many observers connect, each saying `observe` first
  std::vector<control::Command> seen;
  for (int i = 0; i < hal::ControlSocket::kMaxObservers; ++i) {
    obs.push_back(connect_to(s.path()));
    const auto r = exchange(s, obs.back(), "observe\nstatus\nestop\nstep\nobserve\n", 5, &seen);
    ASSERT_EQ(r.size(), 5u) << i;
    // THEN each is an observer that gets status and estop, and is refused the rest
    EXPECT_EQ(r[0], "ok observe: this connection is a read-only observer; it may send status and estop");
    EXPECT_EQ(r[1], "ok status");
    EXPECT_EQ(r[2], "ok estop");
    EXPECT_EQ(r[3], "error: step: refused: observers may only send status and estop (connect without 'observe' to operate)");
    EXPECT_EQ(r[4], "error: observe: this connection is an observer already");
  }
  // AND no operator lost its slot, and the refused lines never reached the controller
  EXPECT_EQ(s.operators(), hal::ControlSocket::kMaxOperators);
  EXPECT_EQ(s.observers(), hal::ControlSocket::kMaxObservers);
  for (std::size_t i = 0; i < ops.size(); ++i) EXPECT_EQ(exchange(s, ops[i], "step\n", 1, nullptr).size(), 1u) << i;
  for (const control::Command& c : seen) EXPECT_TRUE(c.kind == CommandKind::status || c.kind == CommandKind::estop);
  EXPECT_EQ(seen.size(), 2u * hal::ControlSocket::kMaxObservers);
  // AND `observe` after an operator's first line is refused
  const auto late = exchange(s, ops[1], "observe\n", 1, nullptr);
  ASSERT_EQ(late.size(), 1u);
  EXPECT_NE(late[0].find("error: observe: only a connection's first line can make it an observer"), std::string::npos) << late[0];
  for (int fd : ops) ::close(fd);
  for (int fd : obs) ::close(fd);
}

using Mailbox = hal::CommandMailbox<int, int>;

TEST(CommandMailbox, ACancelledRequestIsNeverRun) {
  // GIVEN a posted request the loop has not taken
  Mailbox m;
  ASSERT_TRUE(m.post(7));
  // WHEN the service thread cancels it, and the loop comes to serve afterwards
  EXPECT_TRUE(m.cancel());
  int runs = 0;
  EXPECT_FALSE(m.serve([&](const int&, int&) { ++runs; }));
  // THEN it never ran, nothing is to collect, and the box takes the next request
  EXPECT_EQ(runs, 0);
  int out = 0;
  EXPECT_FALSE(m.collect(out));
  ASSERT_TRUE(m.post(8));
  EXPECT_TRUE(m.serve([&](const int& r, int& a) { a = r * 2, ++runs; }));
  EXPECT_FALSE(m.cancel()) << "a request taken cannot be cancelled any more: its answer comes";
  EXPECT_TRUE(m.collect(out));
  EXPECT_EQ(out, 16);
  EXPECT_EQ(runs, 1);
}

TEST(CommandMailbox, ARequestTheLoopDoesNotTakeByItsDeadlineIsCancelledAndNeverRunsLater) {
  // GIVEN a loop that is stuck (serves nothing) while the service thread asks with a 50 ms deadline
  Mailbox m;
  const std::atomic<bool> run{true};
  int out = -1, runs = 0;
  // WHEN the deadline passes
  EXPECT_EQ(m.ask(5, out, std::chrono::milliseconds(50), run), hal::Asked::cancelled);
  // THEN the loop, coming back, finds nothing to run
  EXPECT_FALSE(m.serve([&](const int&, int&) { ++runs; }));
  EXPECT_EQ(runs, 0);
  EXPECT_EQ(out, -1);
}

TEST(CommandMailbox, ARequestTheLoopTakesIsAnswered) {
  // GIVEN a loop serving between its ticks
  Mailbox m;
  std::atomic<bool> run{true};
  std::thread loop([&] {
    while (run) m.serve([](const int& r, int& a) { a = r + 1; }), std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  // WHEN the service thread asks with a generous deadline, THEN the loop's answer comes back
  int out = 0;
  EXPECT_EQ(m.ask(41, out, std::chrono::seconds(30), run), hal::Asked::answered);
  EXPECT_EQ(out, 42);
  run = false;
  loop.join();
}

TEST(CommandMailbox, RacingTakeAndCancelEitherRunsOnceAndAnswersOrNeverRuns) {
  // GIVEN a loop thread serving as fast as it can and a service thread that cancels each request at once
  Mailbox m;
  std::atomic<bool> stop{false};
  std::atomic<int> runs{0};
  std::thread loop([&] {
    while (!stop) m.serve([&](const int& r, int& a) { a = r, runs.fetch_add(1); });
  });
  int cancelled = 0, answered = 0;
  for (int i = 0; i < 20000; ++i) {
    ASSERT_TRUE(m.post(i));
    if (m.cancel()) {
      ++cancelled;
      continue;
    }
    int out = -1;
    while (!m.collect(out)) std::this_thread::yield();
    // THEN a request not cancelled was taken, and its own answer comes back
    ASSERT_EQ(out, i);
    ++answered;
  }
  stop = true;
  loop.join();
  // AND only the requests that were not cancelled ever ran
  EXPECT_EQ(runs.load(), answered);
  EXPECT_EQ(cancelled + answered, 20000);
}

TEST(ControlSocket, ReplacesAStaleSocketButNeverARegularFile) {
  const std::string path = ::testing::TempDir() + "/pcnld-stale.sock";
  {
    hal::ControlSocket first;
    std::string err;
    ASSERT_TRUE(first.open({path, static_cast<gid_t>(-1), 0660}, err)) << err;
    // As after a crash, the first socket's file is still there when the next run starts.
    hal::ControlSocket second;
    EXPECT_TRUE(second.open({path, static_cast<gid_t>(-1), 0660}, err)) << err;
  }
  const std::string file = ::testing::TempDir() + "/not-a-socket";
  std::ofstream(file) << "keep me";
  hal::ControlSocket s;
  std::string err;
  EXPECT_FALSE(s.open({file, static_cast<gid_t>(-1), 0660}, err));
  EXPECT_NE(err.find("exists and is not a socket; refusing to replace it"), std::string::npos) << err;
  EXPECT_TRUE(std::ifstream(file).good());
}

TEST(ControlSocket, AnUnauthorisedPeerIsRefusedBeforeItsCommandsAreRead) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to run a peer as another user (nobody)";
  const std::string path = ::testing::TempDir() + "/pcnld-auth.sock";
  hal::ControlSocket s;
  std::string err;
  // World-connectable on purpose, so that only the credential check stands in the way.
  ASSERT_TRUE(s.open({path, 0, 0666}, err)) << err;
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  const pid_t child = fork();
  if (child == 0) {
    ::close(pipe_fd[0]);
    if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
    const int fd = connect_to(path);
    if (fd < 0) _exit(4);
    // The daemon may refuse and close before this line arrives (it checks the credentials on
    // accept): then the send fails with EPIPE, which is fine — the refusal is still to be read.
    const char cmd[] = "estop\n";
    (void)send(fd, cmd, sizeof cmd - 1, MSG_NOSIGNAL);
    char b[256] = {};
    ssize_t n = 0;
    for (int i = 0; i < 500 && n <= 0; ++i) n = recv(fd, b, sizeof b - 1, MSG_DONTWAIT), usleep(10000);
    if (write(pipe_fd[1], b, n > 0 ? static_cast<std::size_t>(n) : 0) < 0) _exit(6);
    _exit(0);
  }
  ::close(pipe_fd[1]);
  int handled = 0;
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  while (waitpid(child, &status, WNOHANG) == 0 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    handled += s.poll([](const control::Command&, const hal::Peer&) { return std::string("ok"); }, 10);
  }
  char b[256] = {};
  const ssize_t n = read(pipe_fd[0], b, sizeof b - 1);
  ::close(pipe_fd[0]);
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ASSERT_GT(n, 0);
  EXPECT_NE(std::string(b).find("error: not authorised: uid 65534, gid 65534"), std::string::npos) << b;
  EXPECT_EQ(handled, 0) << "the estop line was never handled";
  hal::Peer nobody{1, 65534, 65534}, root{1, 0, 0};
  EXPECT_FALSE(s.authorised(nobody));
  EXPECT_TRUE(s.authorised(root));
}

}  // namespace
}  // namespace pcnl
