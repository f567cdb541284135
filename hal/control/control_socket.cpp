#include "hal/control/control_socket.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

namespace pcnl::hal {

namespace {

std::string sys(const std::string& what) { return what + " (" + std::strerror(errno) + ")"; }

/// The supplementary groups of a process, from /proc/PID/status ("Groups: 4 24 27").
bool in_group(pid_t pid, gid_t g) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("Groups:", 0) != 0) continue;
    std::istringstream ss(line.substr(7));
    long v;
    while (ss >> v) {
      if (static_cast<gid_t>(v) == g) return true;
    }
  }
  return false;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double seconds(std::int64_t ns) { return static_cast<double>(ns) * 1e-9; }

}  // namespace

ControlSocket::~ControlSocket() { close(); }

bool ControlSocket::open(const ControlSocketConfig& cfg, std::string& error) {
  close();
  cfg_ = cfg;
  sockaddr_un addr{};
  if (cfg.path.empty() || cfg.path.size() >= sizeof addr.sun_path) {
    error = "control socket path '" + cfg.path + "': expected 1 to " + std::to_string(sizeof addr.sun_path - 1) + " characters";
    return false;
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, cfg.path.c_str(), cfg.path.size() + 1);
  listen_fd_ = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) return error = sys("control socket: socket()"), false;
  struct stat st {};
  if (lstat(cfg.path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      error = cfg.path + ": exists and is not a socket; refusing to replace it";
      close();
      return false;
    }
    unlink(cfg.path.c_str());  // a stale socket of an earlier run
  }
  if (bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    error = sys(cfg.path + ": bind");
    close();
    return false;
  }
  bound_ = true;
  group_ = cfg.group == static_cast<gid_t>(-1) ? getegid() : cfg.group;
  if ((cfg.group != static_cast<gid_t>(-1) && chown(cfg.path.c_str(), static_cast<uid_t>(-1), cfg.group) != 0) ||
      chmod(cfg.path.c_str(), static_cast<mode_t>(cfg.mode)) != 0) {
    error = sys(cfg.path + ": setting group " + std::to_string(group_) + " and mode");
    close();
    return false;
  }
  if (listen(listen_fd_, kMaxNew + kMaxOperators + kMaxObservers) != 0) {
    error = sys(cfg.path + ": listen");
    close();
    return false;
  }
  return true;
}

void ControlSocket::close() {
  for (Client& c : clients_) drop(c);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    listen_fd_ = -1;
  }
  if (bound_) unlink(cfg_.path.c_str());  // only the file this object created
  bound_ = false;
}

bool ControlSocket::authorised(const Peer& p) const {
  return p.uid == 0 || p.uid == geteuid() || p.gid == group_ || in_group(p.pid, group_);
}

void ControlSocket::drop(Client& c) {
  if (c.fd >= 0) ::close(c.fd);
  c = Client{};
}

void ControlSocket::reply(Client& c, const std::string& text) {
  const std::string line = text + "\n";
  // Replies are short; a client that does not read is dropped rather than waited for.
  if (send(c.fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT) != static_cast<ssize_t>(line.size())) drop(c);
}

int ControlSocket::count(Role r) const {
  int n = 0;
  for (const Client& c : clients_) n += c.fd >= 0 && c.role == r;
  return n;
}

void ControlSocket::make_room(Role r, std::int64_t now, const Client* keep) {
  const int limit = r == Role::operator_ ? kMaxOperators : r == Role::observer ? kMaxObservers : kMaxNew;
  if (count(r) < limit) return;
  Client* oldest = nullptr;
  for (Client& c : clients_) {
    if (c.fd >= 0 && c.role == r && &c != keep && (!oldest || c.last_ns < oldest->last_ns)) oldest = &c;
  }
  if (!oldest) return;
  const char* who = r == Role::operator_ ? "operators" : r == Role::observer ? "observers" : "connections without a first line";
  char text[200];
  std::snprintf(text, sizeof text,
                "error: closed: idle for %.1f s, the longest of the %d %s, and a new connection needed the slot",
                seconds(now - oldest->last_ns), limit, who);
  reply(*oldest, text);
  drop(*oldest);
}

// A fresh client's first line decides its role; its reply when that line was `observe`.
std::string ControlSocket::take_role(Client& c, bool observe, std::int64_t now) {
  const Role r = observe ? Role::observer : Role::operator_;
  make_room(r, now, &c);
  c.role = r;
  return observe ? "ok observe: this connection is a read-only observer; it may send status and estop" : "";
}

void ControlSocket::expire_idle(std::int64_t now) {
  if (!(cfg_.idle_timeout_s > 0)) return;  // 0: never (the box config allows no such value)
  const auto limit = static_cast<std::int64_t>(cfg_.idle_timeout_s * 1e9);
  for (Client& c : clients_) {
    if (c.fd < 0 || now - c.last_ns < limit) continue;
    char text[160];
    std::snprintf(text, sizeof text, "error: closed: no command for %g s (control.idle_timeout_s); reconnect to go on",
                  cfg_.idle_timeout_s);
    reply(c, text);
    drop(c);
  }
}

void ControlSocket::accept_waiting(std::int64_t now) {
  for (int k = 0; k < kMaxNew; ++k) {  // accept what is waiting, bounded
    const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) break;
    ucred cr{};
    socklen_t len = sizeof cr;
    Client tmp;
    tmp.fd = fd;
    tmp.last_ns = now;
    if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len) == 0) tmp.peer = {cr.pid, cr.uid, cr.gid};
    if (!authorised(tmp.peer)) {
      reply(tmp, "error: not authorised: uid " + std::to_string(tmp.peer.uid) + ", gid " + std::to_string(tmp.peer.gid) +
                     "; the controller accepts root, its own user and members of group " + std::to_string(group_));
      drop(tmp);
      continue;
    }
    // Its role comes with its first line; until then it waits among the fresh ones.
    make_room(Role::fresh, now, nullptr);
    for (Client& c : clients_) {
      if (c.fd < 0) {
        c = tmp;
        break;
      }
    }
  }
}

// A complete line of client c: its reply. `handled` is set when the handler ran.
std::string ControlSocket::answer(Client& c, std::string_view line, const Handler& handler, std::int64_t now, bool& handled) {
  std::size_t b = 0, e = line.size();
  while (b < e && (line[b] == ' ' || line[b] == '\t')) ++b;
  while (e > b && (line[e - 1] == ' ' || line[e - 1] == '\t' || line[e - 1] == '\r')) --e;
  const bool observe = line.substr(b, e - b) == "observe";
  if (c.role == Role::fresh) {
    const std::string r = take_role(c, observe, now);
    if (observe) return r;
  } else if (observe) {
    return c.role == Role::observer
               ? "error: observe: this connection is an observer already"
               : "error: observe: only a connection's first line can make it an observer; connect again and send it first";
  }
  const control::Parsed p = control::parse_command(line);
  if (!p.ok) return p.error.data();
  const control::CommandKind k = p.command.kind;
  if (c.role == Role::observer && k != control::CommandKind::status && k != control::CommandKind::estop) {
    return std::string("error: ") + control::name(k) +
           ": refused: observers may only send status and estop (connect without 'observe' to operate)";
  }
  handled = true;
  return handler(p.command, c.peer);
}

int ControlSocket::read_lines(Client& c, const Handler& handler, std::int64_t now) {
  char chunk[256];
  const ssize_t got = recv(c.fd, chunk, sizeof chunk, MSG_DONTWAIT);
  if (got == 0 || (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
    drop(c);
    return 0;
  }
  int handled = 0;
  for (ssize_t i = 0; i < got && c.fd >= 0; ++i) {
    const char ch = chunk[i];
    if (ch != '\n') {
      if (c.len < control::kMaxLine + 1) c.buf[c.len++] = ch;
      else c.overflow = true;
      continue;
    }
    c.last_ns = now;
    if (c.overflow) {
      if (c.role == Role::fresh) take_role(c, false, now);
      reply(c, "error: line longer than " + std::to_string(control::kMaxLine) + " characters; ignored");
    } else {
      bool ran = false;
      const std::string text = answer(c, std::string_view(c.buf.data(), c.len), handler, now, ran);
      reply(c, text);
      handled += ran;
    }
    if (c.fd >= 0) c.len = 0, c.overflow = false;
  }
  return handled;
}

int ControlSocket::poll(const Handler& handler, int timeout_ms) {
  if (listen_fd_ < 0) return 0;
  pollfd fds[kMaxNew + kMaxOperators + kMaxObservers + 1];
  int n = 0;
  fds[n++] = {listen_fd_, POLLIN, 0};
  for (const Client& c : clients_) {
    if (c.fd >= 0) fds[n++] = {c.fd, POLLIN, 0};
  }
  const int ready = ::poll(fds, static_cast<nfds_t>(n), timeout_ms);
  const std::int64_t now = now_ns();
  int handled = 0;
  if (ready > 0) {
    if (fds[0].revents & POLLIN) accept_waiting(now);
    for (Client& c : clients_) {
      if (c.fd >= 0) handled += read_lines(c, handler, now);
    }
  }
  expire_idle(now);  // after the reads: a line that just arrived keeps its client
  return handled;
}

}  // namespace pcnl::hal
