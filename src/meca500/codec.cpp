#include "src/meca500/codec.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace pcnl::meca500 {

std::size_t FrameSplitter::feed(const char* data, std::size_t n) noexcept {
  if (pos_ > 0 && pos_ == len_) pos_ = len_ = 0;
  if (pos_ > 0 && len_ + n > buf_.size()) {  // compact
    std::memmove(buf_.data(), buf_.data() + pos_, len_ - pos_);
    len_ -= pos_;
    pos_ = 0;
  }
  const std::size_t take = std::min(n, buf_.size() - len_);
  std::memcpy(buf_.data() + len_, data, take);
  len_ += take;
  return take;
}

FrameSplitter::Status FrameSplitter::next(std::string_view& frame) noexcept {
  for (std::size_t i = pos_; i < len_; ++i) {
    const char c = buf_[i];
    const bool end = c == '\0' || (newline_ends_ && c == '\n');
    if (!end) {
      if (static_cast<unsigned char>(c) > 0x7F) bad_char_ = true;
      if (i - pos_ >= kMaxFrame && !discarding_) discarding_ = true;
      continue;
    }
    frame = std::string_view(buf_.data() + pos_, i - pos_);
    if (!frame.empty() && frame.back() == '\r') frame.remove_suffix(1);
    pos_ = i + 1;
    if (discarding_) {
      discarding_ = bad_char_ = false;
      return Status::too_long;
    }
    if (bad_char_) {
      bad_char_ = false;
      return Status::non_ascii;
    }
    return Status::frame;
  }
  // No terminator yet: a frame longer than the limit is dropped as it streams in.
  if (len_ - pos_ > kMaxFrame) {
    discarding_ = true;
    pos_ = len_;
  }
  return Status::need_more;
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

ArgStatus classify_number(std::string_view t, double& v) {
  t = trim(t);
  if (t.empty()) return ArgStatus::empty;
  if (t.front() == '+') t.remove_prefix(1);
  if (t.empty()) return ArgStatus::not_a_number;
  if (t == "True" || t == "true") return v = 1, ArgStatus::number;
  if (t == "False" || t == "false") return v = 0, ArgStatus::number;
  const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
  if (r.ptr != t.data() + t.size()) return ArgStatus::not_a_number;
  if (r.ec == std::errc::result_out_of_range) return ArgStatus::overflow;
  if (r.ec != std::errc()) return ArgStatus::not_a_number;
  return std::isfinite(v) ? ArgStatus::number : ArgStatus::non_finite;
}

/// Client side: nan and inf parse (the caller checks finiteness where it matters).
bool parse_number(std::string_view t, double& v) {
  const ArgStatus s = classify_number(t, v);
  return s == ArgStatus::number || s == ArgStatus::non_finite;
}

}  // namespace

ParseStatus parse_command(std::string_view f, Command& out) noexcept {
  out = Command{};
  f = trim(f);
  if (f.empty()) return ParseStatus::empty;
  if (f.front() == '-') out.silent = true, f.remove_prefix(1);
  const std::size_t open = f.find('(');
  std::string_view name = trim(f.substr(0, open));
  if (name.empty() || name.size() >= out.name.size()) return ParseStatus::syntax;
  for (std::size_t i = 0; i < name.size(); ++i) {
    const char c = name[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok) return ParseStatus::syntax;
    out.name[i] = static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  }
  if (open == std::string_view::npos) return ParseStatus::ok;
  const std::size_t close = f.rfind(')');
  if (close == std::string_view::npos || close < open || !trim(f.substr(close + 1)).empty()) return ParseStatus::syntax;
  out.has_parens = true;
  out.raw_args = f.substr(open + 1, close - open - 1);
  if (trim(out.raw_args).empty()) return ParseStatus::ok;
  std::string_view rest = out.raw_args;
  while (true) {
    const std::size_t comma = rest.find(',');
    if (out.argc == kMaxArgs) {
      out.too_many = true;
      out.args_ok = false;
      break;
    }
    double v = 0;
    const ArgStatus st = classify_number(rest.substr(0, comma), v);
    out.arg_status[static_cast<std::size_t>(out.argc)] = st;
    out.args[static_cast<std::size_t>(out.argc)] = st == ArgStatus::number ? v : 0.0;
    if (st != ArgStatus::number) out.args_ok = false;
    ++out.argc;
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return ParseStatus::ok;
}

std::string_view Command::arg_text(int i) const noexcept {
  std::string_view rest = raw_args;
  for (int k = 0; k < i; ++k) {
    const std::size_t comma = rest.find(',');
    if (comma == std::string_view::npos) return {};
    rest.remove_prefix(comma + 1);
  }
  return trim(rest.substr(0, rest.find(',')));
}

bool parse_reply(std::string_view f, int& code, std::string_view& payload) noexcept {
  if (f.size() < 4 || f.front() != '[') return false;
  const std::size_t c1 = f.find(']');
  if (c1 == std::string_view::npos) return false;
  const std::string_view num = f.substr(1, c1 - 1);
  const auto r = std::from_chars(num.data(), num.data() + num.size(), code);
  if (r.ec != std::errc() || r.ptr != num.data() + num.size()) return false;
  const std::size_t o2 = f.find('[', c1);
  const std::size_t c2 = f.rfind(']');
  if (o2 == std::string_view::npos || c2 <= o2) {
    payload = {};
    return o2 == std::string_view::npos;
  }
  payload = f.substr(o2 + 1, c2 - o2 - 1);
  return true;
}

int parse_numbers(std::string_view p, double* out, int max) noexcept {
  if (trim(p).empty()) return 0;
  int n = 0;
  while (true) {
    const std::size_t comma = p.find(',');
    double v;
    if (!parse_number(p.substr(0, comma), v)) return -1;
    if (n < max) out[n] = v;
    ++n;
    if (comma == std::string_view::npos) break;
    p.remove_prefix(comma + 1);
  }
  return n;
}

void append_reply(std::string& out, int code, std::string_view payload) {
  char head[16];
  const int n = std::snprintf(head, sizeof head, "[%d][", code);
  out.append(head, static_cast<std::size_t>(n));
  out.append(payload);
  out.append("]", 1);
  out.push_back('\0');
}

void append_fixed(std::string& out, double v) {
  char b[40];
  // Never "-0.000000", never exponent notation or inf (spec §2.3).
  const double x = std::isfinite(v) && std::abs(v) >= 5e-7 ? v : 0.0;
  const int n = std::snprintf(b, sizeof b, "%.6f", x);
  out.append(b, static_cast<std::size_t>(n));
}

std::string format_command(std::string_view name, const double* args, int n) {
  std::string s(name);
  s.push_back('(');
  for (int i = 0; i < n; ++i) {
    if (i) s.push_back(',');
    append_fixed(s, args[i]);
  }
  s.push_back(')');
  s.push_back('\0');
  return s;
}

}  // namespace pcnl::meca500
