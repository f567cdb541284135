// The control socket: the command grammar, replies over a real Unix socket, the file's mode,
// a stale socket replaced and a regular file refused, and an unauthorised peer refused before
// anything it sends is read.
#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "hal/control/control_socket.hpp"
#include "src/control/command.hpp"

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

int connect_to(const std::string& path) {
  const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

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
