// pcnl-step's link to pcnld: one request line, one reply line, over the daemon's Unix domain
// stream socket (hal/control/control_socket.hpp). Nothing here blocks without a bound: connect
// has a timeout, so does every reply, and a daemon that closes the socket is reported as such.
//
// After a reply timeout the connection is closed, because a late reply would otherwise be read
// as the answer to the next command; the next request connects again.
#pragma once

#include <cstdint>
#include <string>

namespace pcnl::step {

/// What became of one request.
enum class Delivery : std::uint8_t {
  replied,      ///< `reply` holds the daemon's line (without the newline)
  unreachable,  ///< could not connect; `problem` names the socket and the system's reason
  closed,       ///< the daemon closed the connection (or it failed) before a whole reply came
  timed_out,    ///< no whole reply within the reply timeout
};

struct Exchange {
  Delivery delivery = Delivery::unreachable;
  std::string reply;
  std::string problem;  ///< a sentence for the operator when delivery != replied
  /// pcnld's parting line when it had closed the kept connection since the last request (idle
  /// timeout, evicted for a newcomer): the request went over a new connection.
  std::string notice;
};

/// The console's view of the daemon; tests of callers may script one.
class Transport {
 public:
  virtual ~Transport() = default;
  virtual Exchange request(const std::string& line) = 0;
};

class SocketClient final : public Transport {
 public:
  static constexpr std::size_t kMaxReply = 64 * 1024;  ///< [bytes] a longer line is a broken daemon

  SocketClient(std::string path, double connect_timeout_s, double reply_timeout_s);
  ~SocketClient() override;
  SocketClient(const SocketClient&) = delete;
  SocketClient& operator=(const SocketClient&) = delete;

  /// Connects unless connected. False with `problem` (unreachable: path, reason, what to check).
  bool connect(std::string& problem);
  void disconnect();
  bool connected() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

  /// Sends `line` (connecting first when needed) and reads its reply line. When pcnld had
  /// closed the kept connection (its parting line is in `notice`), on a new connection.
  Exchange request(const std::string& line) override;

 private:
  Exchange attempt(const std::string& line);
  bool send_all(const std::string& data, std::string& why);
  /// Between requests the daemon sends only a parting line before it closes: when anything is
  /// waiting, returns it and disconnects (the next request connects again).
  std::string parting_line();
  /// Reads until a whole line is buffered or `timeout_ms` passes; returns the delivery.
  Delivery read_line(int timeout_ms, std::string& line, std::string& why);

  std::string path_;
  int connect_timeout_ms_;
  int reply_timeout_ms_;
  int fd_ = -1;
  std::string buf_;
};

}  // namespace pcnl::step
