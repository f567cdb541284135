#include "hal/can/socketcan_bus.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace pcnl::hal::can {

SocketCanBus SocketCanBus::adopt(int fd) {
  SocketCanBus b("(adopted)");
  b.fd_ = fd;
  b.adopted_ = true;
  return b;
}

bool SocketCanBus::kernel_supports_can(std::string& why) {
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    why = std::string("socket(PF_CAN, SOCK_RAW, CAN_RAW): ") + std::strerror(errno);
    return false;
  }
  ::close(fd);
  return true;
}

bool SocketCanBus::open(std::string& why) {
  if (adopted_) {
    if (fd_ < 0) return why = "the adopted descriptor is closed", false;
    return true;
  }
  close();
  fd_ = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) return why = std::string("socket(PF_CAN): ") + std::strerror(errno), false;
  const unsigned idx = if_nametoindex(ifname_.c_str());
  if (idx == 0) {
    why = "no CAN interface '" + ifname_ + "' (ip link set " + ifname_ + " up type can bitrate 500000)";
    close();
    return false;
  }
  if (!accept_.empty()) {
    std::vector<can_filter> f;
    for (std::uint32_t id : accept_) f.push_back({id, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG});
    setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, f.data(), static_cast<socklen_t>(f.size() * sizeof(can_filter)));
  }
  const can_err_mask_t err = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_RESTARTED;
  setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err, sizeof err);
  sockaddr_can a{};
  a.can_family = AF_CAN;
  a.can_ifindex = static_cast<int>(idx);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    why = "bind to " + ifname_ + ": " + std::strerror(errno);
    close();
    return false;
  }
  return true;
}

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

int SocketCanBus::read(pcnl::can::Frame& out) noexcept {
  for (int k = 0; k < 64; ++k) {  // skip filtered or malformed reads, bounded
    if (fd_ < 0) return -1;
    can_frame cf;
    const ssize_t r = recv(fd_, &cf, sizeof cf, MSG_DONTWAIT);
    if (r < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR ? 0 : -1;
    if (r == 0) return -1;                               // the other end closed
    if (r != static_cast<ssize_t>(sizeof cf)) continue;  // not a classic frame: discard
    if (cf.len > 8) continue;
    out.id = cf.can_id;
    out.len = cf.len;
    std::memcpy(out.data.data(), cf.data, 8);
    const bool err = (cf.can_id & CAN_ERR_FLAG) != 0;
    if (!err && !accept_.empty() && std::find(accept_.begin(), accept_.end(), cf.can_id & CAN_SFF_MASK) == accept_.end()) {
      continue;
    }
    if (!err && (cf.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG))) continue;  // data frames, standard ids only
    return 1;
  }
  return 0;
}

int SocketCanBus::write(const pcnl::can::Frame& f) noexcept {
  if (fd_ < 0) return -1;
  can_frame cf{};
  cf.can_id = f.id;
  cf.len = f.len;
  std::memcpy(cf.data, f.data.data(), 8);
  const ssize_t w = send(fd_, &cf, sizeof cf, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (w == static_cast<ssize_t>(sizeof cf)) return 1;
  if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == ENOBUFS || errno == EINTR)) return 0;
  return -1;
}

}  // namespace pcnl::hal::can
