#include "tools/pcnl-step/json.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

namespace pcnl::step {

const JsonValue* JsonValue::get(std::string_view key) const {
  if (kind != Kind::object) return nullptr;
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] == key) return &items[i];
  }
  return nullptr;
}

const char* describe(JsonValue::Kind k) {
  switch (k) {
    case JsonValue::Kind::null: return "null";
    case JsonValue::Kind::boolean: return "a boolean";
    case JsonValue::Kind::number: return "a number";
    case JsonValue::Kind::string: return "a string";
    case JsonValue::Kind::array: return "an array";
    case JsonValue::Kind::object: return "an object";
  }
  return "?";
}

namespace {

bool is_ws(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

void append_utf8(std::string& out, std::uint32_t cp) {
  auto byte = [&](std::uint32_t b) { out += static_cast<char>(b); };
  if (cp < 0x80) {
    byte(cp);
  } else if (cp < 0x800) {
    byte(0xC0 | (cp >> 6));
    byte(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    byte(0xE0 | (cp >> 12));
    byte(0x80 | ((cp >> 6) & 0x3F));
    byte(0x80 | (cp & 0x3F));
  } else {
    byte(0xF0 | (cp >> 18));
    byte(0x80 | ((cp >> 12) & 0x3F));
    byte(0x80 | ((cp >> 6) & 0x3F));
    byte(0x80 | (cp & 0x3F));
  }
}

/// The length of the well-formed UTF-8 sequence at s[at] (lead byte >= 0x80), or 0 when it is
/// not one (overlong forms, surrogates and code points above U+10FFFF are not).
std::size_t utf8_length(std::string_view s, std::size_t at) {
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char c = b(at);
  std::size_t n = 0;
  unsigned lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) n = 2;
  else if (c == 0xE0) n = 3, lo = 0xA0;
  else if (c == 0xED) n = 3, hi = 0x9F;
  else if (c >= 0xE1 && c <= 0xEF) n = 3;
  else if (c == 0xF0) n = 4, lo = 0x90;
  else if (c == 0xF4) n = 4, hi = 0x8F;
  else if (c >= 0xF1 && c <= 0xF3) n = 4;
  else return 0;
  if (at + n > s.size() || b(at + 1) < lo || b(at + 1) > hi) return 0;
  for (std::size_t i = 2; i < n; ++i) {
    if (b(at + i) < 0x80 || b(at + i) > 0xBF) return 0;
  }
  return n;
}

class Parser {
 public:
  explicit Parser(std::string_view s) : s_(s) {}

  JsonResult run() {
    JsonResult r;
    ws();
    if (value(r.value, 0)) {
      ws();
      if (at_ < s_.size()) fail("expected the end of the text after the value");
    }
    r.ok = error_.empty();
    if (!r.ok) {
      r.error = error_;
      r.value = JsonValue{};
    }
    return r;
  }

 private:
  /// Records the first error only: "column N: WHAT, found X near ‹excerpt›".
  bool fail(const std::string& what) {
    if (!error_.empty()) return false;
    error_ = "column " + std::to_string(at_ + 1) + ": " + what + ", found " + found() + excerpt();
    return false;
  }

  std::string found() const {
    if (at_ >= s_.size()) return "the end of the text";
    const unsigned char c = static_cast<unsigned char>(s_[at_]);
    char buf[16];
    if (c < 0x20 || c > 0x7E) std::snprintf(buf, sizeof buf, "byte 0x%02X", c);
    else std::snprintf(buf, sizeof buf, "'%c'", static_cast<char>(c));
    return buf;
  }

  /// Up to 20 characters either side of the error, non-printable bytes as '?'.
  std::string excerpt() const {
    const std::size_t b = at_ > 20 ? at_ - 20 : 0, e = std::min(s_.size(), at_ + 20);
    if (e <= b) return "";
    std::string out = " near '";
    if (b > 0) out += "...";
    for (std::size_t i = b; i < e; ++i) {
      const unsigned char c = static_cast<unsigned char>(s_[i]);
      out += c < 0x20 || c > 0x7E ? '?' : static_cast<char>(c);
    }
    if (e < s_.size()) out += "...";
    return out + "'";
  }

  void ws() {
    while (at_ < s_.size() && is_ws(s_[at_])) ++at_;
  }

  bool eat(char c) {
    if (at_ < s_.size() && s_[at_] == c) return ++at_, true;
    return false;
  }

  bool value(JsonValue& out, int depth) {
    if (at_ >= s_.size()) return fail("expected a value");
    switch (s_[at_]) {
      case '{': return object(out, depth);
      case '[': return array(out, depth);
      case '"': return out.kind = JsonValue::Kind::string, string(out.text);
      case 't': return literal("true", out, JsonValue::Kind::boolean, true);
      case 'f': return literal("false", out, JsonValue::Kind::boolean, false);
      case 'n': return literal("null", out, JsonValue::Kind::null, false);
      default:
        if (s_[at_] == '-' || is_digit(s_[at_])) return number(out);
        return fail("expected a value (object, array, string, number, true, false or null)");
    }
  }

  bool literal(std::string_view word, JsonValue& out, JsonValue::Kind kind, bool b) {
    if (s_.substr(at_, word.size()) != word) return fail("expected '" + std::string(word) + "'");
    at_ += word.size();
    out.kind = kind;
    out.boolean = b;
    return true;
  }

  bool nested(int depth) {
    if (depth + 1 > kMaxDepth) return fail("expected at most " + std::to_string(kMaxDepth) + " levels of nesting");
    return true;
  }

  bool object(JsonValue& out, int depth) {
    if (!nested(depth)) return false;
    out.kind = JsonValue::Kind::object;
    ++at_;  // '{'
    ws();
    if (eat('}')) return true;
    for (;;) {
      ws();
      if (at_ >= s_.size() || s_[at_] != '"') return fail("expected a key (a string)");
      const std::size_t key_at = at_;
      std::string key;
      if (!string(key)) return false;
      if (out.get(key)) {
        at_ = key_at;
        return fail("expected each key once, the key \"" + key + "\" is there twice");
      }
      ws();
      if (!eat(':')) return fail("expected ':' after the key \"" + key + "\"");
      ws();
      out.keys.push_back(std::move(key));
      out.items.emplace_back();
      if (!value(out.items.back(), depth + 1)) return false;
      ws();
      if (eat('}')) return true;
      if (!eat(',')) return fail("expected ',' or '}' after the value of \"" + out.keys.back() + "\"");
    }
  }

  bool array(JsonValue& out, int depth) {
    if (!nested(depth)) return false;
    out.kind = JsonValue::Kind::array;
    ++at_;  // '['
    ws();
    if (eat(']')) return true;
    for (;;) {
      ws();
      out.items.emplace_back();
      if (!value(out.items.back(), depth + 1)) return false;
      ws();
      if (eat(']')) return true;
      if (!eat(',')) return fail("expected ',' or ']' after an array item");
    }
  }

  bool hex4(std::uint32_t& v) {
    v = 0;
    for (int i = 0; i < 4; ++i, ++at_) {
      if (at_ >= s_.size()) return fail("expected 4 hex digits after \\u");
      const char c = s_[at_];
      const int d = is_digit(c) ? c - '0' : (c >= 'a' && c <= 'f') ? c - 'a' + 10 : (c >= 'A' && c <= 'F') ? c - 'A' + 10 : -1;
      if (d < 0) return fail("expected 4 hex digits after \\u");
      v = v * 16 + static_cast<std::uint32_t>(d);
    }
    return true;
  }

  bool escape(std::string& out) {
    ++at_;  // '\\'
    if (at_ >= s_.size()) return fail("expected an escape after '\\'");
    const char c = s_[at_];
    const char* simple = "\"\\/bfnrt";
    const char* means = "\"\\/\b\f\n\r\t";
    for (int i = 0; simple[i]; ++i) {
      if (c == simple[i]) return out += means[i], ++at_, true;
    }
    if (c != 'u') return fail("expected one of \\\" \\\\ \\/ \\b \\f \\n \\r \\t \\uXXXX");
    ++at_;
    std::uint32_t cp = 0;
    if (!hex4(cp)) return false;
    if (cp >= 0xDC00 && cp <= 0xDFFF) return at_ -= 6, fail("expected a high surrogate before the low surrogate \\u" + hex(cp));
    if (cp >= 0xD800 && cp <= 0xDBFF) {
      if (s_.substr(at_, 2) != "\\u") return fail("expected a low surrogate \\uDC00-\\uDFFF after \\u" + hex(cp));
      at_ += 2;
      std::uint32_t lo = 0;
      if (!hex4(lo)) return false;
      if (lo < 0xDC00 || lo > 0xDFFF) return at_ -= 6, fail("expected a low surrogate \\uDC00-\\uDFFF after \\u" + hex(cp));
      cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
    }
    append_utf8(out, cp);
    return true;
  }

  static std::string hex(std::uint32_t v) {
    char buf[8];
    std::snprintf(buf, sizeof buf, "%04X", static_cast<unsigned>(v));
    return buf;
  }

  bool string(std::string& out) {
    ++at_;  // '"'
    for (;;) {
      if (at_ >= s_.size()) return fail("expected '\"' to end the string");
      const unsigned char c = static_cast<unsigned char>(s_[at_]);
      if (c == '"') return ++at_, true;
      if (c == '\\') {
        if (!escape(out)) return false;
      } else if (c < 0x20) {
        return fail("expected no raw control character in a string (escape it)");
      } else if (c < 0x80) {
        out += static_cast<char>(c);
        ++at_;
      } else {
        const std::size_t n = utf8_length(s_, at_);
        if (n == 0) return fail("expected UTF-8 text in a string");
        out.append(s_.substr(at_, n));
        at_ += n;
      }
    }
  }

  bool number(JsonValue& out) {
    const std::size_t b = at_;
    eat('-');
    if (eat('0')) {
      if (at_ < s_.size() && is_digit(s_[at_])) return fail("expected no leading zero in a number");
    } else if (at_ < s_.size() && is_digit(s_[at_])) {
      while (at_ < s_.size() && is_digit(s_[at_])) ++at_;
    } else {
      return fail("expected a digit");
    }
    if (eat('.')) {
      if (at_ >= s_.size() || !is_digit(s_[at_])) return fail("expected a digit after the decimal point");
      while (at_ < s_.size() && is_digit(s_[at_])) ++at_;
    }
    if (at_ < s_.size() && (s_[at_] == 'e' || s_[at_] == 'E')) {
      ++at_;
      if (!eat('+')) eat('-');
      if (at_ >= s_.size() || !is_digit(s_[at_])) return fail("expected a digit in the exponent");
      while (at_ < s_.size() && is_digit(s_[at_])) ++at_;
    }
    double v = 0.0;
    const auto r = std::from_chars(s_.data() + b, s_.data() + at_, v);
    if (r.ec != std::errc() || r.ptr != s_.data() + at_ || !std::isfinite(v)) {
      at_ = b;
      return fail("expected a number within the range of a double");
    }
    out.kind = JsonValue::Kind::number;
    out.number = v;
    return true;
  }

  std::string_view s_;
  std::size_t at_ = 0;
  std::string error_;
};

}  // namespace

JsonResult parse_json(std::string_view text) { return Parser(text).run(); }

}  // namespace pcnl::step
