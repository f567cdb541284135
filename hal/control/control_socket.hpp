// The controller's control socket: a Unix domain stream socket, its file group-owned and
// mode 0660 by default, that checks every peer's credentials (SO_PEERCRED, and the peer's
// supplementary groups) before it reads a byte. Clients send line commands
// (src/control/command.hpp); each line gets one reply line. Malformed or unauthorised input gets
// "error: …" and changes nothing.
//
// Nobody can lock the console out: a client that sends no line for idle_timeout_s is told so and
// closed. A connection's first line decides its role: `observe` makes it a read-only observer
// (slots of its own; it may send only `status` and `estop`: whoever sees a hazard may stop, as
// in the roles of /work/shared/specs/web-console.md §5.4), any other line an operator's. When
// the role's slots are full the newcomer evicts that role's client idle longest, which is told
// why before it is closed; connections that have sent nothing yet wait in slots of their own
// (the oldest evicted when those are full), so they never take an operator's or observer's.
//
// Single-threaded and non-blocking: poll() does a bounded amount of work (accept, read, reply)
// and is called from the daemon's service thread, never from the control tick.
#pragma once

#include <sys/types.h>

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "src/control/command.hpp"

namespace pcnl::hal {

struct ControlSocketConfig {
  std::string path;                      ///< e.g. /run/pcnl/pcnld.sock
  gid_t group = static_cast<gid_t>(-1);  ///< owner group of the socket file; -1: the process's
  unsigned mode = 0660;                  ///< file mode of the socket
  double idle_timeout_s = 60;            ///< [s] a client silent this long is closed (box: control.idle_timeout_s); 0: never
};

struct Peer {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
};

class ControlSocket {
 public:
  static constexpr int kMaxOperators = 8;  ///< connections that may command
  static constexpr int kMaxObservers = 8;  ///< read-only connections (first line `observe`), beside them
  static constexpr int kMaxNew = 4;        ///< connections that have not sent their first line yet
  ControlSocket() = default;
  ~ControlSocket();
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  /// Creates the socket (replacing a stale file), sets its group and mode, listens. False with
  /// `error` naming the path and the system's reason.
  bool open(const ControlSocketConfig& cfg, std::string& error);
  void close();

  /// Accepts and serves for at most `timeout_ms`: every complete line is parsed and, when
  /// valid and allowed to the client's role, handed to `handler`, whose return value is the
  /// reply; idle clients are closed. Returns lines handled.
  using Handler = std::function<std::string(const control::Command&, const Peer&)>;
  int poll(const Handler& handler, int timeout_ms);

  /// Whether a peer may command the robot: root, the daemon's own user, or a member (primary
  /// or supplementary) of the socket's group.
  bool authorised(const Peer& p) const;

  const std::string& path() const { return cfg_.path; }
  gid_t group() const { return group_; }
  /// Connected clients of each role (for tests and status).
  int operators() const { return count(Role::operator_); }
  int observers() const { return count(Role::observer); }
  int connected() const { return count(Role::fresh) + operators() + observers(); }

 private:
  enum class Role : std::uint8_t { fresh, operator_, observer };  ///< fresh: no line yet
  struct Client {
    int fd = -1;
    Peer peer;
    Role role = Role::fresh;
    std::int64_t last_ns = 0;  ///< [ns] steady clock: accepted or its last complete line
    std::array<char, control::kMaxLine + 2> buf{};
    std::size_t len = 0;
    bool overflow = false;
  };
  void drop(Client& c);
  void reply(Client& c, const std::string& text);
  int count(Role r) const;
  void accept_waiting(std::int64_t now);
  /// Frees a slot of role r when all are taken: the client of that role idle longest (not
  /// `keep`) is told why and closed.
  void make_room(Role r, std::int64_t now, const Client* keep);
  std::string take_role(Client& c, bool observe, std::int64_t now);
  void expire_idle(std::int64_t now);
  int read_lines(Client& c, const Handler& handler, std::int64_t now);
  std::string answer(Client& c, std::string_view line, const Handler& handler, std::int64_t now, bool& handled);

  ControlSocketConfig cfg_;
  int listen_fd_ = -1;
  bool bound_ = false;  ///< the socket file is ours to remove
  gid_t group_ = 0;
  std::array<Client, kMaxNew + kMaxOperators + kMaxObservers> clients_{};
};

}  // namespace pcnl::hal
