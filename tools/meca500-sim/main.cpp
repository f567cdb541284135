// meca500-sim: a Meca500 on a TCP port, speaking the robot's text API (specs/meca500-protocol.md)
// so that our driver, or Mecademic's own mecademicpy client, can drive it as if it were the
// robot. One control client at a time; monitoring on the control port (fw 9.x band); motion
// in real time from the same model as the in-process simulated arm. Faults by option or by the
// side channel: drop the connection, delay replies, freeze monitoring, enter an error, stick a joint.
// --journal keeps what the control clients sent, line by line, as it arrives. This file parses
// the options and opens the sockets; the event loop is server.cpp.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>

#include "src/meca500/robot_model.hpp"
#include "tools/common/cli.hpp"
#include "tools/meca500-sim/server.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(meca500-sim — a Meca500 emulator on TCP (the robot's text API, fw 9.x band)

usage:
  meca500-sim [--host 127.0.0.1] [--port 10000] [--allow-remote] [--version 9.1.0]
              [--interval-s 0.016666] [--homing-s 0.5] [--reply-delay-ms 0] [--fault-port N]
              [--journal FILE]

  --host ADDR        address to listen on (default 127.0.0.1); anything but loopback needs
                     --allow-remote, because a real robot network may be on the same link
  --port N           control port (default 10000; 0 picks a free one); the chosen port is
                     printed on stdout as "port N"
  --version V        firmware version in the greeting (keep 9.x: single socket, no JSON)
  --interval-s T     monitoring interval (default 0.016666 s, 60 Hz)
  --homing-s T       how long homing takes (default 0.5 s)
  --reply-delay-ms D hold every outgoing frame for D ms (0 to 10000)
  --fault-port N     also listen on 127.0.0.1:N (0 picks a free one, printed as "fault-port N")
                     for fault commands, one per line, each answered "ok" or "error: ..."
                     (a bad argument changes nothing):
                       drop            close the control connection
                       delay MS        hold every outgoing frame for MS ms (0 to 10000)
                       freeze on|off   stop / restart the monitoring stream
                       error           enter the error state with a motion error [3005]
                       stick J         joint J (1 to 6) stops following; stick none: none
  --journal FILE     append to FILE, as it arrives, every command frame of the control client
                     as "<n> <frame>" (n counts the served connections from 1), and the lines
                     "<n> connected" / "<n> disconnected"; one write per line, no buffering,
                     so FILE shows what the robot received last even after its client died.
                     Bytes outside printable ASCII are written as \xNN; empty frames are left out
  -h, --help         this text

The emulator answers the connect-time queries, activation and homing, the motion queue
(MoveJoints, MoveJointsRel, MoveJointsVel with SetVelTimeout, Delay, SetCheckpoint and the
joint queue parameters) within the joint limits and speeds of a Meca500 R3, SyncCmdQueue, the
Get queries, and streams monitoring (2026, 2027, 2200, 2201, [2210], 2230) on the control port
after SetCtrlPortMonitoring(1). Cartesian moves answer [1040] (not supported here). A malformed
argument (not a number, NaN or infinite, out of range, fractional where an integer is due, the
wrong count) is answered [1003], naming the argument; on a queued command it is a motion error
(the error state), elsewhere it changes nothing. One control client at a time: any other is
answered [3001] and closed at once, however many arrive together; after the client goes, the
next one is served ([3000]) with the robot's state as it was left (motion paused).

examples:
  meca500-sim
  meca500-sim --port 0 --fault-port 10099 --interval-s 0.004
  meca500-sim --port 0 --journal /tmp/meca500.journal
)";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

int listen_on(const std::string& host, int port, int* bound_port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return -1;
  const int one = 1;
  setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1) {
    close(fd);
    errno = EINVAL;
    return -1;
  }
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(fd, SOMAXCONN) != 0) {
    const int e = errno;
    close(fd);
    errno = e;
    return -1;
  }
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  if (bound_port) *bound_port = ntohs(a.sin_port);
  return fd;
}

struct Options {
  std::string host;
  int port = 10000;
  meca500::RobotConfig robot;
  double delay_ms = 0;
  int fault_port = -1;  // -1: no fault channel
  std::string journal;  // empty: none
};

Options parse_options(int argc, char** argv) {
  const cli::Args args(argc, argv, 1,
                       {"host", "port", "version", "interval-s", "homing-s", "reply-delay-ms", "fault-port", "journal"},
                       {"allow-remote"});
  Options o;
  o.host = args.value_or("host", "127.0.0.1");
  if (o.host.rfind("127.", 0) != 0 && !args.flag("allow-remote")) {
    throw cli::UsageError("--host " + o.host + ": not a loopback address; add --allow-remote to listen there on purpose");
  }
  const double port = args.number_or("port", 10000);
  if (!(port >= 0 && port <= 65535 && port == std::floor(port)))
    throw cli::UsageError("--port: expected a whole number from 0 to 65535");
  o.port = static_cast<int>(port);
  meca500::RobotConfig& cfg = o.robot;
  cfg.version = args.value_or("version", cfg.version);
  cfg.monitoring_interval = args.number_or("interval-s", cfg.monitoring_interval);
  if (!(cfg.monitoring_interval >= 0.001 && cfg.monitoring_interval <= 1))
    throw cli::UsageError("--interval-s: expected 0.001 to 1");
  cfg.homing_time = args.number_or("homing-s", cfg.homing_time);
  if (!(cfg.homing_time >= 0 && cfg.homing_time <= 60)) throw cli::UsageError("--homing-s: expected 0 to 60");
  o.delay_ms = args.number_or("reply-delay-ms", 0);
  if (!(o.delay_ms >= 0 && o.delay_ms <= 10000)) throw cli::UsageError("--reply-delay-ms: expected 0 to 10000");
  if (args.value("fault-port")) {
    const double fault_port = args.number_or("fault-port", -1);
    if (!(fault_port >= 0 && fault_port <= 65535 && fault_port == std::floor(fault_port))) {
      throw cli::UsageError("--fault-port: expected a whole number from 0 to 65535, found " + *args.value("fault-port"));
    }
    o.fault_port = static_cast<int>(fault_port);
  }
  o.journal = args.value_or("journal", "");
  if (args.value("journal") && o.journal.empty()) throw cli::UsageError("--journal: expected a file name");
  return o;
}

int serve(const Options& o) {
  int bound = 0;
  const int lfd = listen_on(o.host, o.port, &bound);
  if (lfd < 0) {
    std::fprintf(stderr, "meca500-sim: cannot listen on %s:%d: %s\n", o.host.c_str(), o.port, std::strerror(errno));
    return 1;
  }
  int ffd = -1, fault_bound = 0;
  if (o.fault_port >= 0) {
    ffd = listen_on("127.0.0.1", o.fault_port, &fault_bound);
    if (ffd < 0) {
      std::fprintf(stderr, "meca500-sim: cannot listen on the fault port: %s\n", std::strerror(errno));
      return 1;
    }
  }
  int jfd = -1;
  if (!o.journal.empty()) {
    jfd = open(o.journal.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (jfd < 0) {
      std::fprintf(stderr, "meca500-sim: --journal %s: cannot open for appending: %s\n", o.journal.c_str(), std::strerror(errno));
      return 1;
    }
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  std::printf("port %d\n", bound);
  if (ffd >= 0) std::printf("fault-port %d\n", fault_bound);
  std::fflush(stdout);
  std::fprintf(stderr, "meca500-sim: %s v%s on %s:%d\n", o.robot.model.c_str(), o.robot.version.c_str(), o.host.c_str(), bound);
  meca500_sim::Server(o.robot, o.delay_ms, lfd, ffd, meca500_sim::Journal(jfd)).run(&g_stop);
  if (jfd >= 0) close(jfd);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "-h") || !std::strcmp(argv[i], "--help")) {
      std::fputs(kUsage, stdout);
      return 0;
    }
  }
  try {
    return serve(parse_options(argc, argv));
  } catch (const cli::UsageError& e) {
    std::fprintf(stderr, "meca500-sim: %s (see meca500-sim --help)\n", e.what());
    return 2;
  }
}
