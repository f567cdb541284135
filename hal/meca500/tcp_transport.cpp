#include "hal/meca500/tcp_transport.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace pcnl::hal::meca500 {

OpenStatus TcpTransport::give_up(std::string& why, const std::string& reason) {
  why = "connect to " + peer_ + ": " + reason;
  close();
  return OpenStatus::failed;
}

OpenStatus TcpTransport::begin_open(std::string& why) {
  close();
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port_));
  if (inet_pton(AF_INET, host_.c_str(), &a.sin_addr) != 1) {
    why = "'" + host_ + "' is not an IPv4 address (the Meca500 takes a literal address)";
    return OpenStatus::failed;
  }
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return why = std::string("socket: ") + std::strerror(errno), OpenStatus::failed;
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  fd_ = fd;
  if (connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) return OpenStatus::open;  // loopback may be immediate
  if (errno != EINPROGRESS) return give_up(why, std::strerror(errno));
  connecting_ = true;
  connect_deadline_ns_ = now_ns() + static_cast<std::int64_t>(timeout_ * 1e9);
  return OpenStatus::pending;
}

OpenStatus TcpTransport::poll_open(std::string& why) {
  if (fd_ < 0) return why = "connect to " + peer_ + ": not started", OpenStatus::failed;
  if (!connecting_) return OpenStatus::open;
  pollfd p{fd_, POLLOUT, 0};
  if (poll(&p, 1, 0) != 1) {  // never waits
    if (now_ns() < connect_deadline_ns_) return OpenStatus::pending;
    return give_up(why, "no answer within " + std::to_string(timeout_) + " s");
  }
  int err = 0;
  socklen_t len = sizeof err;
  getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
  if (err != 0) return give_up(why, std::strerror(err));
  connecting_ = false;
  return OpenStatus::open;
}

bool TcpTransport::open(std::string& why) {
  OpenStatus s = begin_open(why);
  while (s == OpenStatus::pending) {
    pollfd p{fd_, POLLOUT, 0};
    poll(&p, 1, 10);  // the connect timeout is poll_open's
    s = poll_open(why);
  }
  return s == OpenStatus::open;
}

void TcpTransport::close() noexcept {
  const int fd = fd_.exchange(-1);
  if (fd >= 0) ::close(fd);
  connecting_ = false;
}

long TcpTransport::send(const char* p, std::size_t n) noexcept {
  if (!is_open()) return -1;
  const ssize_t w = ::send(fd_, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
  if (w >= 0) return static_cast<long>(w);
  return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
}

long TcpTransport::recv(char* p, std::size_t n) noexcept {
  if (!is_open()) return -1;
  const ssize_t r = ::recv(fd_, p, n, MSG_DONTWAIT);
  if (r > 0) return static_cast<long>(r);
  if (r == 0) return -1;  // orderly close
  return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
}

void TcpTransport::panic_send(const char* p, std::size_t n) noexcept {
  const int saved = errno;  // a signal handler must leave errno as it found it
  const int fd = fd_.load();
  if (fd >= 0) (void)::send(fd, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
  errno = saved;
}

std::int64_t TcpTransport::now_ns() const noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

void TcpTransport::wait(std::int64_t ns) {
  if (fd_ < 0 || ns <= 0) return;
  pollfd p{fd_, POLLIN, 0};
  poll(&p, 1, static_cast<int>(ns / 1'000'000 + 1));  // wake early when data arrives
}

}  // namespace pcnl::hal::meca500
