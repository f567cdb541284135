// The controller's control socket: a Unix domain stream socket, its file group-owned and
// mode 0660 by default, that checks every peer's credentials (SO_PEERCRED, and the peer's
// supplementary groups) before it reads a byte. Clients send line commands
// (src/control/command.hpp); each line gets one reply line. Malformed or unauthorised input gets
// "error: …" and changes nothing.
//
// Single-threaded and non-blocking: poll() does a bounded amount of work (accept, read, reply)
// and is called from the daemon's service thread, never from the control tick.
#pragma once

#include <sys/types.h>

#include <array>
#include <functional>
#include <string>

#include "src/control/command.hpp"

namespace pcnl::hal {

struct ControlSocketConfig {
  std::string path;                      ///< e.g. /run/pcnl/pcnld.sock
  gid_t group = static_cast<gid_t>(-1);  ///< owner group of the socket file; -1: the process's
  unsigned mode = 0660;                  ///< file mode of the socket
};

struct Peer {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
};

class ControlSocket {
 public:
  static constexpr int kMaxClients = 8;
  ControlSocket() = default;
  ~ControlSocket();
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  /// Creates the socket (replacing a stale file), sets its group and mode, listens. False with
  /// `error` naming the path and the system's reason.
  bool open(const ControlSocketConfig& cfg, std::string& error);
  void close();

  /// Accepts and serves for at most `timeout_ms`: every complete line is parsed and, when
  /// valid, handed to `handler`, whose return value is the reply. Returns lines handled.
  int poll(const std::function<std::string(const control::Command&, const Peer&)>& handler, int timeout_ms);

  /// Whether a peer may command the robot: root, the daemon's own user, or a member (primary
  /// or supplementary) of the socket's group.
  bool authorised(const Peer& p) const;

  const std::string& path() const { return cfg_.path; }
  gid_t group() const { return group_; }

 private:
  struct Client {
    int fd = -1;
    Peer peer;
    std::array<char, control::kMaxLine + 2> buf{};
    std::size_t len = 0;
    bool overflow = false;
  };
  void drop(Client& c);
  void reply(Client& c, const std::string& text);

  ControlSocketConfig cfg_;
  int listen_fd_ = -1;
  bool bound_ = false;  ///< the socket file is ours to remove
  gid_t group_ = 0;
  std::array<Client, kMaxClients> clients_{};
};

}  // namespace pcnl::hal
