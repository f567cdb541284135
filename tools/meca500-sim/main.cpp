// meca500-sim: a Meca500 on a TCP port, speaking the robot's text API (specs/meca500-protocol.md)
// so that our driver, or Mecademic's own mecademicpy client, can drive it as if it were the
// robot. One control client at a time; monitoring on the control port (fw 9.x band); motion
// in real time from the same model as the in-process simulated arm. Faults by option or by the
// side channel: drop the connection, delay replies, freeze monitoring, enter an error, stick a joint.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <string>

#include "src/meca500/codec.hpp"
#include "src/meca500/robot_model.hpp"
#include "tools/common/cli.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(meca500-sim — a Meca500 emulator on TCP (the robot's text API, fw 9.x band)

usage:
  meca500-sim [--host 127.0.0.1] [--port 10000] [--allow-remote] [--version 9.1.0]
              [--interval-s 0.016666] [--homing-s 0.5] [--reply-delay-ms 0] [--fault-port N]

  --host ADDR        address to listen on (default 127.0.0.1); anything but loopback needs
                     --allow-remote, because a real robot network may be on the same link
  --port N           control port (default 10000; 0 picks a free one); the chosen port is
                     printed on stdout as "port N"
  --version V        firmware version in the greeting (keep 9.x: single socket, no JSON)
  --interval-s T     monitoring interval (default 0.016666 s, 60 Hz)
  --homing-s T       how long homing takes (default 0.5 s)
  --reply-delay-ms D hold every outgoing frame for D ms
  --fault-port N     also listen on 127.0.0.1:N for fault commands, one per line:
                       drop | delay MS | freeze on|off | error | stick J (1-6) | stick none
  -h, --help         this text

The emulator answers the connect-time queries, activation and homing, the motion queue
(MoveJoints, MoveJointsRel, MoveJointsVel with SetVelTimeout, Delay, SetCheckpoint and the
joint queue parameters) within the joint limits and speeds of a Meca500 R3, SyncCmdQueue, the
Get queries, and streams monitoring (2026, 2027, 2200, 2201, [2210], 2230) on the control port
after SetCtrlPortMonitoring(1). Cartesian moves answer [1040] (not supported here).

examples:
  meca500-sim
  meca500-sim --port 0 --fault-port 10099 --interval-s 0.004
)";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

std::int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int listen_on(const std::string& host, int port, int* bound_port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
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
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || listen(fd, 4) != 0) {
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

struct Client {
  int fd = -1;
  meca500::FrameSplitter in{true};
  std::string out;                                        // ready to send
  std::deque<std::pair<std::int64_t, std::string>> held;  // delayed frames
};

void close_client(Client& c) {
  if (c.fd >= 0) close(c.fd);
  c.fd = -1;
  c.out.clear();
  c.held.clear();
  c.in = meca500::FrameSplitter(true);
}

struct Options {
  std::string host;
  int port = 10000;
  meca500::RobotConfig robot;
  double delay_ms = 0;
  int fault_port = -1;  // -1: no fault channel
};

Options parse_options(int argc, char** argv) {
  const cli::Args args(argc, argv, 1, {"host", "port", "version", "interval-s", "homing-s", "reply-delay-ms", "fault-port"},
                       {"allow-remote"});
  Options o;
  o.host = args.value_or("host", "127.0.0.1");
  if (o.host.rfind("127.", 0) != 0 && !args.flag("allow-remote")) {
    throw cli::UsageError("--host " + o.host + ": not a loopback address; add --allow-remote to listen there on purpose");
  }
  const double port = args.number_or("port", 10000);
  if (!(port >= 0 && port <= 65535 && port == static_cast<int>(port))) throw cli::UsageError("--port: expected 0 to 65535");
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
  const double fault_port = args.number_or("fault-port", -1);
  if (fault_port >= 0) o.fault_port = static_cast<int>(fault_port);
  return o;
}

/// The emulator's event loop: the listening sockets, the one control client, the fault
/// channel, and the model they drive. Each poll round collects what the model says in `out_`
/// and hands it to the client (held back by the reply delay).
class Server {
 public:
  Server(const meca500::RobotConfig& cfg, double delay_ms, int lfd, int ffd)
      : robot_(cfg), delay_ms_(delay_ms), lfd_(lfd), ffd_(ffd) {
    out_.reserve(1 << 16);
  }
  ~Server() {
    close_client(client_);
    close(lfd_);
  }
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  void run() {
    while (!g_stop) round();
  }

 private:
  void round() {
    pollfd p[4];
    int n = 0;
    p[n++] = {lfd_, POLLIN, 0};
    if (client_.fd >= 0) p[n++] = {client_.fd, static_cast<short>(POLLIN | (client_.out.empty() ? 0 : POLLOUT)), 0};
    if (ffd_ >= 0) p[n++] = {ffd_, POLLIN, 0};
    if (fault_client_ >= 0) p[n++] = {fault_client_, POLLIN, 0};
    poll(p, static_cast<nfds_t>(n), 1);  // 1 ms: the model integrates in 1 ms steps
    const std::int64_t t = now_us();
    out_.clear();
    for (int i = 0; i < n; ++i) {
      if (!(p[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      if (p[i].fd == lfd_) accept_control(t);
      else if (p[i].fd == client_.fd) read_control(t);
      else if (p[i].fd == ffd_) accept_fault();
      else if (p[i].fd == fault_client_) read_fault(t);
    }
    robot_.advance(now_us(), out_);
    if (client_.fd >= 0) send_to_client(t);
  }

  void accept_control(std::int64_t t) {
    const int fd = accept4(lfd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    if (client_.fd >= 0) {  // the single-client rule
      std::string refuse;
      meca500::append_reply(refuse, 3001, "Another user is already connected, closing connection.");
      (void)!write(fd, refuse.data(), refuse.size());
      close(fd);
      return;
    }
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    client_.fd = fd;
    robot_.connect(t, out_);
  }

  void drop_client(std::int64_t t) {
    robot_.disconnect(t);
    close_client(client_);
  }

  void read_control(std::int64_t t) {
    char buf[4096];
    const ssize_t r = recv(client_.fd, buf, sizeof buf, 0);
    if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR)) return drop_client(t);
    std::size_t off = 0;
    while (r > 0 && off < static_cast<std::size_t>(r)) {
      off += client_.in.feed(buf + off, static_cast<std::size_t>(r) - off);
      std::string_view f;
      for (auto st = client_.in.next(f); st != meca500::FrameSplitter::Status::need_more; st = client_.in.next(f)) {
        if (st == meca500::FrameSplitter::Status::too_long) meca500::append_reply(out_, 3003, "Command too long.");
        else if (st == meca500::FrameSplitter::Status::non_ascii)
          meca500::append_reply(out_, 1001, "Empty command or command unrecognized. - Command: '(non-ASCII)'");
        else robot_.command(f, t, out_);
      }
    }
  }

  void accept_fault() {
    const int fd = accept4(ffd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) return;
    if (fault_client_ >= 0) close(fault_client_);
    fault_client_ = fd;
    fault_line_.clear();
  }

  void read_fault(std::int64_t t) {
    char buf[256];
    const ssize_t r = read(fault_client_, buf, sizeof buf);
    if (r <= 0) {
      close(fault_client_);
      fault_client_ = -1;
      return;
    }
    fault_line_.append(buf, static_cast<std::size_t>(r));
    for (std::size_t nl; (nl = fault_line_.find('\n')) != std::string::npos; fault_line_.erase(0, nl + 1)) {
      const std::string answer = apply_fault(fault_line_.substr(0, nl), t);
      (void)!write(fault_client_, answer.data(), answer.size());
    }
  }

  /// One line of the fault channel; the answer to send back.
  std::string apply_fault(const std::string& cmd, std::int64_t t) {
    if (cmd == "drop") {
      if (client_.fd >= 0) drop_client(t);
    } else if (cmd.rfind("delay ", 0) == 0) {
      delay_ms_ = std::atof(cmd.c_str() + 6);
    } else if (cmd == "freeze on" || cmd == "freeze off") {
      robot_.freeze_monitoring(cmd == "freeze on");
    } else if (cmd == "error") {
      robot_.inject_error(t, out_);
    } else if (cmd == "stick none") {
      robot_.stick_joint(-1);
    } else if (cmd.rfind("stick ", 0) == 0 && std::atoi(cmd.c_str() + 6) >= 1 && std::atoi(cmd.c_str() + 6) <= 6) {
      robot_.stick_joint(std::atoi(cmd.c_str() + 6) - 1);
    } else {
      return "error: expected drop | delay MS | freeze on|off | error | stick J | stick none\n";
    }
    return "ok\n";
  }

  void send_to_client(std::int64_t t) {
    if (!out_.empty()) {
      if (delay_ms_ > 0) client_.held.emplace_back(t + static_cast<std::int64_t>(delay_ms_ * 1000), out_);
      else client_.out += out_;
    }
    while (!client_.held.empty() && client_.held.front().first <= t) {
      client_.out += client_.held.front().second;
      client_.held.pop_front();
    }
    if (client_.out.empty()) return;
    const ssize_t w = send(client_.fd, client_.out.data(), client_.out.size(), MSG_NOSIGNAL);
    if (w > 0) client_.out.erase(0, static_cast<std::size_t>(w));
    else if (w < 0 && errno != EAGAIN && errno != EINTR) drop_client(t);
    if (client_.out.size() > (8u << 20)) {  // a client that stopped reading
      std::fprintf(stderr, "meca500-sim: client not reading, dropped\n");
      drop_client(t);
    }
  }

  meca500::RobotModel robot_;
  double delay_ms_;
  int lfd_, ffd_;
  Client client_;
  int fault_client_ = -1;
  std::string fault_line_;
  std::string out_;
};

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
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  std::printf("port %d\n", bound);
  if (ffd >= 0) std::printf("fault-port %d\n", fault_bound);
  std::fflush(stdout);
  std::fprintf(stderr, "meca500-sim: %s v%s on %s:%d\n", o.robot.model.c_str(), o.robot.version.c_str(), o.host.c_str(), bound);
  Server(o.robot, o.delay_ms, lfd, ffd).run();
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
