#include "src/meca500/client.hpp"

#include <cmath>

namespace pcnl::meca500 {

namespace {
/// A robot number that must be an integer in [lo, hi] (timestamps, ids): false otherwise, so
/// that a hostile or garbled value never reaches an out-of-range conversion.
bool whole(double v, double lo, double hi) { return v >= lo && v <= hi && v == std::floor(v); }
}  // namespace

void ClientState::feed(const char* data, std::size_t n, std::int64_t now_ns) noexcept {
  std::size_t off = 0;
  while (off < n) {
    off += split_.feed(data + off, n - off);
    std::string_view f;
    for (auto st = split_.next(f); st != FrameSplitter::Status::need_more; st = split_.next(f)) {
      if (st == FrameSplitter::Status::frame) frame(f, now_ns);
      else ++malformed_;
    }
  }
}

void ClientState::frame(std::string_view f, std::int64_t now_ns) noexcept {
  int code = 0;
  std::string_view p;
  if (!parse_reply(f, code, p) || code < 0 || code >= 4000) {
    ++malformed_;
    return;
  }
  ++seen_[code];
  double v[8];
  switch (code) {
    case 3000:
    case 3001:
    case 3002:
    case 3053:
      if (greeting_ == 0) greeting_ = code;
      return;
    case 2007: {
      const int k = parse_numbers(p, v, 8);
      if (k < 6) return void(++malformed_);
      flags_ = StatusFlags{v[0] != 0, v[1] != 0, v[2] != 0, v[3] != 0, v[4] != 0, v[5] != 0, k > 6 && v[6] != 0};
      has_status_ = true;
      return;
    }
    case 2210:
    case 2200: {
      if (code == 2200 && have_encoders_) return;  // encoders win when enabled
      const int k = parse_numbers(p, v, 8);
      if (k < 7 || !whole(v[0], 0, 9.0e15)) return void(++malformed_);
      for (int i = 1; i < 7; ++i) {
        if (!std::isfinite(v[i])) return void(++malformed_);
      }
      if (code == 2210) have_encoders_ = true;
      pending_us_ = static_cast<std::int64_t>(v[0]);
      for (int i = 0; i < 6; ++i) pending_[i] = v[i + 1];
      pending_valid_ = true;
      return;
    }
    case 2230:
      // A cycle completes; stale timestamps (lower than the previous one) are ignored.
      if (pending_valid_ && pending_us_ >= robot_us_) {
        joints_ = pending_;
        robot_us_ = pending_us_;
        cycle_ns_ = now_ns;
        ++cycles_;
      }
      pending_valid_ = false;
      return;
    case 3030: {
      const int k = parse_numbers(p, v, 1);
      if (k == 1 && whole(v[0], 0, 1e9)) last_checkpoint_ = static_cast<int>(v[0]);
      return;
    }
    case 2097: {
      const int k = parse_numbers(p, v, 1);
      if (k == 1 && whole(v[0], -1e9, 1e9)) last_sync_ = static_cast<int>(v[0]);
      return;
    }
    default:
      if ((code >= 1000 && code < 2000) || code == 3005 || code == 3006 || code == 3009 || code == 3029 || code == 3041 ||
          code == 3049) {
        last_error_ = code;
      }
      return;
  }
}

}  // namespace pcnl::meca500
