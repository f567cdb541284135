#include "tools/meca500-sim/server.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cstdio>

namespace pcnl::meca500_sim {

namespace {

std::int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

constexpr std::int64_t kRefusedLingerUs = 1'000'000;  // how long a refused client may take to go
constexpr std::size_t kMaxFaultLine = 256;
constexpr const char* kFaultUsage = "drop | delay MS | freeze on|off | error | stick J (1-6) | stick none";

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

FaultCommand fault_error(std::string text) {
  FaultCommand f;
  f.kind = FaultCommand::Kind::invalid;
  f.answer = "error: " + text + "\n";
  return f;
}

FaultCommand fault_ok(FaultCommand::Kind kind) {
  FaultCommand f;
  f.kind = kind;
  f.answer = "ok\n";
  return f;
}

}  // namespace

// ------------------------------------------------------------------------------ journal

void Journal::line(int connection, std::string_view text) const {
  if (fd_ < 0) return;
  std::string l = std::to_string(connection);
  l.push_back(' ');
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (u >= 0x20 && u < 0x7F && u != '\\') {
      l.push_back(ch);
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02X", u);
      l += b;
    }
  }
  l.push_back('\n');
  (void)!write(fd_, l.data(), l.size());  // O_APPEND: one line per write, never interleaved
}

// ------------------------------------------------------------------------------ fault channel

FaultCommand parse_fault(std::string_view line) {
  line = trim(line);
  if (line.empty()) return {};
  const std::size_t sp = line.find(' ');
  const std::string_view verb = line.substr(0, sp);
  const std::string_view arg = sp == std::string_view::npos ? std::string_view{} : trim(line.substr(sp + 1));
  const std::string found = "'" + std::string(arg.substr(0, 40)) + "'";
  if (verb == "drop" || verb == "error") {
    if (!arg.empty()) return fault_error(std::string(verb) + ": takes no argument, found " + found);
    return fault_ok(verb == "drop" ? FaultCommand::Kind::drop : FaultCommand::Kind::error);
  }
  if (verb == "delay") {
    double ms = 0;
    const auto r = std::from_chars(arg.data(), arg.data() + arg.size(), ms);
    const bool number = !arg.empty() && r.ec == std::errc() && r.ptr == arg.data() + arg.size();
    if (!number || !(ms >= 0 && ms <= 10000))
      return fault_error("delay: expected a number of ms from 0 to 10000, found " + found);
    FaultCommand f = fault_ok(FaultCommand::Kind::delay);
    f.delay_ms = ms;
    return f;
  }
  if (verb == "freeze") {
    if (arg == "on") return fault_ok(FaultCommand::Kind::freeze);
    if (arg == "off") return fault_ok(FaultCommand::Kind::unfreeze);
    return fault_error("freeze: expected on or off, found " + found);
  }
  if (verb == "stick") {
    if (arg == "none") return fault_ok(FaultCommand::Kind::unstick);
    int j = 0;
    const auto r = std::from_chars(arg.data(), arg.data() + arg.size(), j);
    if (arg.empty() || r.ec != std::errc() || r.ptr != arg.data() + arg.size() || j < 1 || j > 6) {
      return fault_error("stick: expected a joint 1 to 6 or none, found " + found);
    }
    FaultCommand f = fault_ok(FaultCommand::Kind::stick);
    f.joint = j - 1;
    return f;
  }
  return fault_error("unknown fault command '" + std::string(line.substr(0, 40)) + "'; expected " + kFaultUsage);
}

// ------------------------------------------------------------------------------ server

Server::Server(const meca500::RobotConfig& cfg, double delay_ms, int lfd, int ffd, Journal journal)
    : robot_(cfg), delay_ms_(delay_ms), lfd_(lfd), ffd_(ffd), journal_(journal) {
  out_.reserve(1 << 16);
}

Server::~Server() {
  if (client_.fd >= 0) {
    close(client_.fd);
    journal_.line(client_.number, "disconnected");
  }
  for (const Refused& r : refused_) close(r.fd);
  if (fault_client_ >= 0) close(fault_client_);
  if (ffd_ >= 0) close(ffd_);
  close(lfd_);
}

void Server::run(const volatile std::sig_atomic_t* stop) {
  while (!*stop) round();
}

void Server::round() {
  std::vector<pollfd> p;
  p.reserve(4 + refused_.size());
  // The client before the listening socket: a client that hung up is let go before a newcomer
  // is judged (a reconnecting controller is not refused by its own old connection).
  if (client_.fd >= 0) p.push_back({client_.fd, static_cast<short>(POLLIN | (client_.out.empty() ? 0 : POLLOUT)), 0});
  p.push_back({lfd_, POLLIN, 0});
  if (ffd_ >= 0) p.push_back({ffd_, POLLIN, 0});
  if (fault_client_ >= 0) p.push_back({fault_client_, POLLIN, 0});
  const std::size_t first_refused = p.size();
  for (const Refused& r : refused_) p.push_back({r.fd, POLLIN, 0});
  poll(p.data(), static_cast<nfds_t>(p.size()), 1);  // 1 ms: the model integrates in 1 ms steps
  const std::int64_t t = now_us();
  out_.clear();
  std::vector<int> readable;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!(p[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
    if (i >= first_refused) readable.push_back(p[i].fd);
    else if (p[i].fd == client_.fd) read_control(t);
    else if (p[i].fd == lfd_) accept_control(t);
    else if (p[i].fd == ffd_) accept_fault();
    else if (p[i].fd == fault_client_) read_fault(t);
  }
  drain_refused(t, readable);
  robot_.advance(now_us(), out_);
  if (client_.fd >= 0) send_to_client(t);
}

bool Server::client_hung_up() const {
  pollfd p{client_.fd, POLLRDHUP, 0};
  return poll(&p, 1, 0) == 1 && (p.revents & (POLLRDHUP | POLLHUP | POLLERR));
}

void Server::accept_control(std::int64_t t) {
  // Every pending connection in this round, so that a burst of them is answered at once.
  for (int fd; (fd = accept4(lfd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC)) >= 0;) {
    if (client_.fd >= 0 && client_hung_up()) {
      read_control(t);  // what it sent before it went, then it goes
      if (client_.fd >= 0) drop_client(t);
    }
    if (client_.fd >= 0) {  // the single-client rule
      std::string refuse;
      meca500::append_reply(refuse, 3001, "Another user is already connected, closing connection.");
      (void)!write(fd, refuse.data(), refuse.size());
      // Half-close and read what it sends until it goes: closing with unread data would reset
      // the connection, and the client could lose the [3001] before reading it.
      shutdown(fd, SHUT_WR);
      refused_.push_back({fd, t + kRefusedLingerUs});
      continue;
    }
    const int one = 1;
    setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    client_.fd = fd;
    client_.number = ++connections_;
    journal_.line(client_.number, "connected");
    robot_.connect(t, out_);
  }
}

void Server::drain_refused(std::int64_t t, const std::vector<int>& readable) {
  for (std::size_t i = 0; i < refused_.size();) {
    Refused& r = refused_[i];
    bool gone = t >= r.until_us;
    for (const int fd : readable) {
      if (fd != r.fd) continue;
      char sink[512];
      const ssize_t n = recv(r.fd, sink, sizeof sink, 0);
      gone = gone || n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR);
    }
    if (!gone) {
      ++i;
      continue;
    }
    close(r.fd);
    r = refused_.back();
    refused_.pop_back();
  }
}

void Server::drop_client(std::int64_t t) {
  robot_.disconnect(t);
  out_.clear();  // what the model said this round was for the client that went, not the next one
  close(client_.fd);
  journal_.line(client_.number, "disconnected");
  client_.fd = -1;
  client_.out.clear();
  client_.held.clear();
  client_.in = meca500::FrameSplitter(true);
}

void Server::read_control(std::int64_t t) {
  // Until the socket is empty (bounded), so that a hang-up behind a burst of data is seen now.
  for (int reads = 0; reads < 64 && client_.fd >= 0; ++reads) {
    char buf[4096];
    const ssize_t r = recv(client_.fd, buf, sizeof buf, 0);
    if (r < 0 && (errno == EAGAIN || errno == EINTR)) return;
    if (r <= 0) return drop_client(t);
    std::size_t off = 0;
    while (off < static_cast<std::size_t>(r)) {
      off += client_.in.feed(buf + off, static_cast<std::size_t>(r) - off);
      take_frames(t);
    }
  }
}

void Server::take_frames(std::int64_t t) {
  using Status = meca500::FrameSplitter::Status;
  std::string_view f;
  for (Status st = client_.in.next(f); st != Status::need_more; st = client_.in.next(f)) {
    if (st == Status::too_long) {
      journal_.line(client_.number, "(a frame over 1024 bytes, dropped: [3003])");
      meca500::append_reply(out_, 3003, "Command too long.");
    } else if (st == Status::non_ascii) {
      journal_.line(client_.number, f);
      meca500::append_reply(out_, 1001, "Empty command or command unrecognized. - Command: '(non-ASCII)'");
    } else {
      if (!f.empty()) journal_.line(client_.number, f);
      robot_.command(f, t, out_);
    }
  }
}

void Server::accept_fault() {
  const int fd = accept4(ffd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd < 0) return;
  if (fault_client_ >= 0) close(fault_client_);
  fault_client_ = fd;
  fault_line_.clear();
}

void Server::read_fault(std::int64_t t) {
  char buf[256];
  const ssize_t r = read(fault_client_, buf, sizeof buf);
  if (r <= 0) {
    close(fault_client_);
    fault_client_ = -1;
    return;
  }
  fault_line_.append(buf, static_cast<std::size_t>(r));
  for (std::size_t nl; (nl = fault_line_.find('\n')) != std::string::npos; fault_line_.erase(0, nl + 1)) {
    const std::string answer = apply_fault(std::string_view(fault_line_).substr(0, nl), t);
    (void)!write(fault_client_, answer.data(), answer.size());
  }
  if (fault_line_.size() > kMaxFaultLine) {
    const std::string answer = "error: a fault line is at most 256 bytes; discarded\n";
    (void)!write(fault_client_, answer.data(), answer.size());
    fault_line_.clear();
  }
}

std::string Server::apply_fault(std::string_view line, std::int64_t t) {
  const FaultCommand f = parse_fault(line);
  switch (f.kind) {
    case FaultCommand::Kind::none:
    case FaultCommand::Kind::invalid: break;
    case FaultCommand::Kind::drop:
      if (client_.fd >= 0) drop_client(t);
      break;
    case FaultCommand::Kind::delay: delay_ms_ = f.delay_ms; break;
    case FaultCommand::Kind::freeze: robot_.freeze_monitoring(true); break;
    case FaultCommand::Kind::unfreeze: robot_.freeze_monitoring(false); break;
    case FaultCommand::Kind::error: robot_.inject_error(t, out_); break;
    case FaultCommand::Kind::stick: robot_.stick_joint(f.joint); break;
    case FaultCommand::Kind::unstick: robot_.stick_joint(-1); break;
  }
  return f.answer;
}

void Server::send_to_client(std::int64_t t) {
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
  else if (w < 0 && errno != EAGAIN && errno != EINTR) return drop_client(t);
  if (client_.out.size() > (8u << 20)) {  // a client that stopped reading
    std::fprintf(stderr, "meca500-sim: client not reading, dropped\n");
    drop_client(t);
  }
}

}  // namespace pcnl::meca500_sim
