#include "hal/control/control_socket.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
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
  if (listen(listen_fd_, kMaxClients) != 0) {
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

int ControlSocket::poll(const std::function<std::string(const control::Command&, const Peer&)>& handler, int timeout_ms) {
  if (listen_fd_ < 0) return 0;
  pollfd fds[kMaxClients + 1];
  int n = 0;
  fds[n++] = {listen_fd_, POLLIN, 0};
  for (const Client& c : clients_) {
    if (c.fd >= 0) fds[n++] = {c.fd, POLLIN, 0};
  }
  if (::poll(fds, static_cast<nfds_t>(n), timeout_ms) <= 0) return 0;
  int handled = 0;
  if (fds[0].revents & POLLIN) {
    for (int k = 0; k < kMaxClients; ++k) {  // accept what is waiting, bounded
      const int fd = accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) break;
      ucred cr{};
      socklen_t len = sizeof cr;
      Peer peer;
      if (getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cr, &len) == 0) peer = {cr.pid, cr.uid, cr.gid};
      Client* slot = nullptr;
      for (Client& c : clients_) {
        if (c.fd < 0) {
          slot = &c;
          break;
        }
      }
      Client tmp;
      tmp.fd = fd;
      tmp.peer = peer;
      if (!authorised(peer)) {
        reply(tmp, "error: not authorised: uid " + std::to_string(peer.uid) + ", gid " + std::to_string(peer.gid) +
                       "; the controller accepts root, its own user and members of group " + std::to_string(group_));
        drop(tmp);
        continue;
      }
      if (!slot) {
        reply(tmp, "error: busy: " + std::to_string(kMaxClients) + " clients are connected already");
        drop(tmp);
        continue;
      }
      *slot = tmp;
    }
  }
  for (Client& c : clients_) {
    if (c.fd < 0) continue;
    char chunk[256];
    const ssize_t got = recv(c.fd, chunk, sizeof chunk, MSG_DONTWAIT);
    if (got == 0 || (got < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
      drop(c);
      continue;
    }
    for (ssize_t i = 0; i < got && c.fd >= 0; ++i) {
      const char ch = chunk[i];
      if (ch != '\n') {
        if (c.len < control::kMaxLine + 1) c.buf[c.len++] = ch;
        else c.overflow = true;
        continue;
      }
      if (c.overflow) {
        reply(c, "error: line longer than " + std::to_string(control::kMaxLine) + " characters; ignored");
      } else {
        const control::Parsed p = control::parse_command(std::string_view(c.buf.data(), c.len));
        reply(c, p.ok ? handler(p.command, c.peer) : std::string(p.error.data()));
        ++handled;
      }
      if (c.fd >= 0) c.len = 0, c.overflow = false;
    }
  }
  return handled;
}

}  // namespace pcnl::hal
