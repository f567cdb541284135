#include "hal/meca500/sim_transport.hpp"

#include <algorithm>
#include <cstring>

namespace pcnl::hal::meca500 {

SimTransport::SimTransport(pcnl::meca500::RobotConfig cfg, std::int64_t start_ns) : robot_(std::move(cfg)), now_ns_(start_ns) {
  out_.reserve(1 << 16);
}

bool SimTransport::open(std::string& why) {
  close();
  if (down_) {
    why = "the simulated link is down (restore() brings it back)";
    return false;
  }
  out_.clear();
  out_pos_ = 0;
  in_ = pcnl::meca500::FrameSplitter(true);
  broken_ = false;
  open_ = true;
  if (busy_) {
    busy_ = false;
    pcnl::meca500::append_reply(out_, 3001, "Another user is already connected, closing connection.");
    return true;  // the refusal arrives as data, then the link closes
  }
  robot_.connect(now_ns_ / 1000, out_);
  return true;
}

OpenStatus SimTransport::poll_open(std::string& why) {
  if (open_) return OpenStatus::open;
  why = down_ ? "the simulated link is down" : "not opened";
  return OpenStatus::failed;
}

void SimTransport::close() noexcept {
  if (open_ && !broken_) robot_.disconnect(now_ns_ / 1000);
  open_ = false;
}

void SimTransport::drop() noexcept {
  if (open_) robot_.disconnect(now_ns_ / 1000);
  broken_ = true;
  down_ = true;
}

void SimTransport::panic_send(const char* p, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n && panic_len_ < panic_.size(); ++i) panic_[panic_len_++] = p[i];  // no library call
}

long SimTransport::send(const char* p, std::size_t n) noexcept {
  if (!open_ || broken_) return -1;
  std::size_t off = 0;
  while (off < n) {
    off += in_.feed(p + off, n - off);
    std::string_view f;
    for (auto st = in_.next(f); st != pcnl::meca500::FrameSplitter::Status::need_more; st = in_.next(f)) {
      if (st == pcnl::meca500::FrameSplitter::Status::frame) robot_.command(f, now_ns_ / 1000, out_);
      else pcnl::meca500::append_reply(out_, 3003, "Command too long.");
    }
  }
  return static_cast<long>(n);
}

long SimTransport::recv(char* p, std::size_t n) noexcept {
  if (!open_) return -1;
  if (broken_ && out_pos_ >= out_.size()) return -1;
  if (!broken_) robot_.advance(now_ns_ / 1000, out_);
  const std::size_t k = std::min(n, out_.size() - out_pos_);
  std::memcpy(p, out_.data() + out_pos_, k);
  out_pos_ += k;
  if (out_pos_ == out_.size()) out_.clear(), out_pos_ = 0;
  if (k == 0 && out_.empty() && broken_) return -1;
  return static_cast<long>(k);
}

void SimTransport::advance(std::int64_t ns) noexcept {
  now_ns_ += ns;
  if (open_ && !broken_) robot_.advance(now_ns_ / 1000, out_);
}

}  // namespace pcnl::hal::meca500
