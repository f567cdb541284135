// meca500-sim's event loop: the listening control socket, the one control client and the
// refused ones, the fault side channel, the journal, and the robot model they drive. The robot
// takes one control client: every other connection is accepted and answered [3001] at once (as
// many as arrive together: the listen backlog is the system's maximum and every pending
// connection is accepted in the same round), and a client that has hung up is let go before a
// newcomer is judged, so a controller that reconnects gets [3000] again.
#pragma once

#include <csignal>
#include <cstdint>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

#include "src/meca500/codec.hpp"
#include "src/meca500/robot_model.hpp"

namespace pcnl::meca500_sim {

/// --journal: what the control clients sent, as it arrives: "<n> <frame>" per frame, and
/// "<n> connected" / "<n> disconnected", n counting the served connections from 1. One write()
/// per line, straight to the file (no user-space buffer), so the file holds the last command
/// even when the client, or the emulator, dies right after. Bytes outside printable ASCII are
/// written as \xNN.
class Journal {
 public:
  explicit Journal(int fd = -1) : fd_(fd) {}
  bool on() const { return fd_ >= 0; }
  void line(int connection, std::string_view text) const;

 private:
  int fd_;
};

/// One line of the fault side channel; the answer to send back ("ok\n" or "error: …\n"), or ""
/// for a blank line. Every argument is checked before anything changes.
struct FaultCommand {
  enum class Kind : std::uint8_t { none, drop, delay, freeze, unfreeze, error, stick, unstick, invalid };
  Kind kind = Kind::none;
  double delay_ms = 0;  ///< delay: 0 to 10000
  int joint = -1;       ///< stick: 0 to 5
  std::string answer;
};
FaultCommand parse_fault(std::string_view line);

class Server {
 public:
  /// `lfd`: the control socket (listening, non-blocking); `ffd`: the fault channel's or -1.
  Server(const meca500::RobotConfig& cfg, double delay_ms, int lfd, int ffd, Journal journal);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;
  /// Serves until *stop becomes nonzero (a signal handler sets it).
  void run(const volatile std::sig_atomic_t* stop);

 private:
  struct Client {
    int fd = -1;
    int number = 0;  ///< the journal's connection number
    meca500::FrameSplitter in{true};
    std::string out;                                        // ready to send
    std::deque<std::pair<std::int64_t, std::string>> held;  // delayed frames
  };
  struct Refused {
    int fd;
    std::int64_t until_us;  // drained, then closed, by this time at the latest
  };

  void round();
  void accept_control(std::int64_t t);
  bool client_hung_up() const;
  void drop_client(std::int64_t t);
  void read_control(std::int64_t t);
  void take_frames(std::int64_t t);
  void drain_refused(std::int64_t t, const std::vector<int>& readable);
  void accept_fault();
  void read_fault(std::int64_t t);
  std::string apply_fault(std::string_view line, std::int64_t t);
  void send_to_client(std::int64_t t);

  meca500::RobotModel robot_;
  double delay_ms_;
  int lfd_, ffd_;
  Journal journal_;
  Client client_;
  int connections_ = 0;
  std::vector<Refused> refused_;
  int fault_client_ = -1;
  std::string fault_line_;
  std::string out_;
};

}  // namespace pcnl::meca500_sim
