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

bool TcpTransport::open(std::string& why) {
  close();
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port_));
  if (inet_pton(AF_INET, host_.c_str(), &a.sin_addr) != 1) {
    why = "'" + host_ + "' is not an IPv4 address (the Meca500 takes a literal address)";
    return false;
  }
  fd_ = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) return why = std::string("socket: ") + std::strerror(errno), false;
  const int one = 1;
  setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 && errno != EINPROGRESS) {
    why = "connect to " + host_ + ":" + std::to_string(port_) + ": " + std::strerror(errno);
    close();
    return false;
  }
  pollfd p{fd_, POLLOUT, 0};
  if (poll(&p, 1, static_cast<int>(timeout_ * 1000)) != 1) {
    why = "connect to " + host_ + ":" + std::to_string(port_) + ": no answer within " + std::to_string(timeout_) + " s";
    close();
    return false;
  }
  int err = 0;
  socklen_t len = sizeof err;
  getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
  if (err != 0) {
    why = "connect to " + host_ + ":" + std::to_string(port_) + ": " + std::strerror(err);
    close();
    return false;
  }
  return true;
}

void TcpTransport::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

long TcpTransport::send(const char* p, std::size_t n) noexcept {
  if (fd_ < 0) return -1;
  const ssize_t w = ::send(fd_, p, n, MSG_NOSIGNAL | MSG_DONTWAIT);
  if (w >= 0) return static_cast<long>(w);
  return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
}

long TcpTransport::recv(char* p, std::size_t n) noexcept {
  if (fd_ < 0) return -1;
  const ssize_t r = ::recv(fd_, p, n, MSG_DONTWAIT);
  if (r > 0) return static_cast<long>(r);
  if (r == 0) return -1;  // orderly close
  return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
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
