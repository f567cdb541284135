#include "tools/pcnl-step/connection.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace pcnl::step {

namespace {

using Clock = std::chrono::steady_clock;

int to_ms(double s) { return static_cast<int>(std::lround(std::fmax(0.0, std::fmin(s, 86400.0)) * 1000.0)); }

/// Milliseconds left until `deadline` (0 when past).
int left_ms(Clock::time_point deadline) {
  const auto d = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return d > 0 ? static_cast<int>(d) : 0;
}

std::string seconds(int ms) {
  const double s = ms / 1000.0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

/// "'step'" for the messages; a long line is cut.
std::string quoted(const std::string& line) { return "'" + (line.size() > 40 ? line.substr(0, 40) + "..." : line) + "'"; }

}  // namespace

SocketClient::SocketClient(std::string path, double connect_timeout_s, double reply_timeout_s)
    : path_(std::move(path)), connect_timeout_ms_(to_ms(connect_timeout_s)), reply_timeout_ms_(to_ms(reply_timeout_s)) {}

SocketClient::~SocketClient() { disconnect(); }

void SocketClient::disconnect() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  buf_.clear();
}

bool SocketClient::connect(std::string& problem) {
  if (fd_ >= 0) return true;
  const std::string hint = "; check that pcnld is running and that this user is in the socket's group (ls -l " + path_ + ")";
  sockaddr_un addr{};
  if (path_.empty() || path_.size() >= sizeof addr.sun_path) {
    problem = "cannot connect to pcnld: socket path '" + path_ + "' must have 1 to " + std::to_string(sizeof addr.sun_path - 1) +
              " characters";
    return false;
  }
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    problem = std::string("cannot connect to pcnld: socket(): ") + std::strerror(errno);
    return false;
  }
  const auto deadline = Clock::now() + std::chrono::milliseconds(connect_timeout_ms_);
  int err = 0;
  // A Unix socket whose listen backlog is full says EAGAIN; try again until the deadline.
  while (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    err = errno;
    if (err == EINTR) continue;
    if (err == EINPROGRESS) {
      pollfd p{fd, POLLOUT, 0};
      socklen_t len = sizeof err;
      if (::poll(&p, 1, left_ms(deadline)) == 1 && getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) == 0 && err == 0) break;
      if (err == 0 || err == EINPROGRESS) err = ETIMEDOUT;
    } else if (err == EAGAIN && left_ms(deadline) > 0) {
      ::poll(nullptr, 0, 10);
      continue;
    } else if (err == EAGAIN) {
      err = ETIMEDOUT;
    }
    ::close(fd);
    problem = "cannot connect to pcnld at " + path_ + ": " + std::strerror(err) +
              (err == ETIMEDOUT ? " (after " + seconds(connect_timeout_ms_) + ")" : "") + hint;
    return false;
  }
  fd_ = fd;
  buf_.clear();
  return true;
}

bool SocketClient::send_all(const std::string& data, std::string& why) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(reply_timeout_ms_);
  std::size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = ::send(fd_, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd_, POLLOUT, 0};
      if (::poll(&p, 1, left_ms(deadline)) <= 0 && left_ms(deadline) == 0) return why = "timed out sending", false;
      continue;
    }
    why = std::strerror(errno);
    return false;
  }
  return true;
}

Delivery SocketClient::read_line(int timeout_ms, std::string& line, std::string& why) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    const auto nl = buf_.find('\n');
    if (nl != std::string::npos) {
      line = buf_.substr(0, nl);
      buf_.erase(0, nl + 1);
      if (!line.empty() && line.back() == '\r') line.pop_back();
      return Delivery::replied;
    }
    if (buf_.size() > kMaxReply)
      return why = "a reply line longer than " + std::to_string(kMaxReply) + " bytes", Delivery::closed;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, left_ms(deadline));
    if (r < 0 && errno == EINTR) continue;
    if (r == 0) return Delivery::timed_out;
    char chunk[4096];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n > 0) {
      buf_.append(chunk, static_cast<std::size_t>(n));
    } else if (n == 0) {
      return why = buf_.empty() ? "" : "after a partial reply '" + buf_.substr(0, 40) + "'", Delivery::closed;
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      return why = std::strerror(errno), Delivery::closed;
    }
  }
}

std::string SocketClient::parting_line() {
  if (fd_ < 0) return "";
  pollfd p{fd_, POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0) return "";
  std::string said = buf_;
  char chunk[4096];
  for (ssize_t n; (n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT)) > 0 && said.size() < kMaxReply;)
    said.append(chunk, static_cast<std::size_t>(n));
  disconnect();
  while (!said.empty() && (said.back() == '\n' || said.back() == '\r')) said.pop_back();
  return said.empty() ? "pcnld had closed the connection" : said;
}

Exchange SocketClient::request(const std::string& line) {
  std::string notice = parting_line();
  Exchange x = attempt(line);
  // pcnld closing this connection (idle, or evicted for a newcomer) just as the line went out
  // answers with its parting line and never reads the line: send it again, once, on a new one.
  if (x.delivery == Delivery::replied && x.reply.rfind("error: closed: ", 0) == 0) {
    notice = x.reply;
    disconnect();
    x = attempt(line);
  }
  x.notice = notice;
  return x;
}

Exchange SocketClient::attempt(const std::string& line) {
  Exchange x;
  if (!connect(x.problem)) return x;
  std::string why;
  const bool sent = send_all(line + "\n", why);
  // A daemon that refuses a peer says why and closes at once: its line may be waiting although
  // the send failed, so read before judging.
  std::string send_why = why;
  why.clear();
  x.delivery = read_line(sent ? reply_timeout_ms_ : 100, x.reply, why);
  if (x.delivery == Delivery::replied) return x;
  if (!sent) x.delivery = Delivery::closed, why = send_why;
  if (x.delivery == Delivery::timed_out) {
    x.problem = "no reply from pcnld on " + path_ + " to " + quoted(line) + " within " + seconds(reply_timeout_ms_) +
                "; disconnected (the command may or may not have been carried out)";
  } else {
    x.problem =
        "pcnld closed the connection on " + path_ + " before replying to " + quoted(line) + (why.empty() ? "" : " (" + why + ")");
  }
  disconnect();
  return x;
}

}  // namespace pcnl::step
