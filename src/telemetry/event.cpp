#include "src/telemetry/event.hpp"

#include <cstdarg>
#include <iterator>
#include <cstdio>
#include <fstream>
#include <stdexcept>

#include "src/config/fnv1a.hpp"
#include "src/safety/interlock.hpp"
#include "src/telemetry/bytes.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::telemetry {

namespace {

const char* device_name(std::uint8_t d) {
  static constexpr const char* kNames[] = {"haptic", "arm", "safety_node"};
  return d < 3 ? kNames[d] : "device?";
}

std::string interlock_of(std::uint8_t k) {
  return k < safety::kInterlockCount ? std::string(safety::name(static_cast<safety::Interlock>(k))) : "bit" + std::to_string(k);
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

}  // namespace

const char* event_kind_name(std::uint8_t kind) noexcept {
  static constexpr const char* kNames[kEventKindCount] = {"state", "trip",    "latch_cleared", "device_up", "device_down",
                                                          "fault", "command", "config",        "plan",      "lost",
                                                          "setup"};
  return kind < kEventKindCount ? kNames[kind] : "?";
}

const char* setup_action_name(std::uint8_t a) noexcept {
  static constexpr const char* kNames[] = {"pose",         "pose_dropped", "calibration", "touch", "touch_dropped", "registration",
                                           "verify",       "save",         "use",         "invalidate", "suspect",
                                           "axis_start",   "axis_pose",    "axis",        "pivot_mode"};
  return a < std::size(kNames) ? kNames[a] : "?";
}

void EventRecord::say(const char* fmt, ...) noexcept {
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(text.data(), text.size(), fmt, ap);
  va_end(ap);
  text.back() = '\0';
}

void encode(const EventRecord& e, std::uint32_t sequence, std::uint8_t* out) noexcept {
  bytes::Put p{out};
  p.u(kEventMagic);
  p.u(sequence);
  p.u(e.t_ns);
  p.u(e.tick);
  p.u(static_cast<std::uint8_t>(e.kind));
  p.u(e.subject);
  p.u(std::uint16_t{0});
  p.u(static_cast<std::uint32_t>(e.index));
  p.u(e.from);
  p.u(e.to);
  p.d(e.value);
  p.d(e.limit);
  p.u(e.hash);
  // The text up to its NUL, then zeros: no stale bytes of an earlier event reach the file.
  bool ended = false;
  for (char c : e.text) {
    ended = ended || c == '\0';
    *p.p++ = ended ? 0 : static_cast<std::uint8_t>(c);
  }
  p.u(crc32(out + 4, 4 + kEventPayloadBytes));
}

EventRecord decode_event(const std::uint8_t* payload) noexcept {
  bytes::Get g{payload};
  EventRecord e;
  e.t_ns = g.u<std::int64_t>();
  e.tick = g.u<std::uint64_t>();
  e.kind = static_cast<EventKind>(g.u<std::uint8_t>());
  e.subject = g.u<std::uint8_t>();
  (void)g.u<std::uint16_t>();
  e.index = static_cast<std::int32_t>(g.u<std::uint32_t>());
  e.from = g.u<std::uint32_t>();
  e.to = g.u<std::uint32_t>();
  e.value = g.d();
  e.limit = g.d();
  e.hash = g.u<std::uint64_t>();
  for (char& c : e.text) c = static_cast<char>(*g.p++);
  e.text.back() = '\0';
  return e;
}

std::uint64_t file_hash(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot open the file to hash it");
  std::uint64_t h = config::kFnv1aOffset;  // FNV-1a 64 over the bytes, in 4 KiB pieces
  char b[4096];
  while (in.read(b, sizeof b) || in.gcount() > 0)
    h = config::fnv1a64(std::string_view(b, static_cast<std::size_t>(in.gcount())), h);
  return h;
}

std::string hash_text(std::uint64_t h) {
  char b[24];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(h));
  return b;
}

std::string event_text(const EventRecord& e) {
  std::string s = e.text.data();
  switch (e.kind) {
    case EventKind::config:
    case EventKind::plan: return s + " (fnv1a64 " + hash_text(e.hash) + ")";
    case EventKind::trip:
      return s + " [value " + number(e.value) + ", limit " + number(e.limit) + " SI" +
             (e.index >= 0 ? ", index " + std::to_string(e.index) : "") + "]";
    case EventKind::device_up:
    case EventKind::device_down: return std::string(device_name(e.subject)) + (s.empty() ? "" : ": " + s);
    case EventKind::setup: return std::string(setup_action_name(e.subject)) + ": " + s;
    default: return s;
  }
}

std::string event_json(const EventRecord& e, std::int64_t start_ns, EventStateNames names) {
  std::string j = "{\"t_s\":" + number(static_cast<double>(e.t_ns - start_ns) * 1e-9) + ",\"tick\":" + std::to_string(e.tick) +
                  ",\"kind\":\"" + event_kind_name(static_cast<std::uint8_t>(e.kind)) + "\"";
  auto str = [&](const char* key, const std::string& v) {
    j += std::string(",\"") + key + "\":\"";
    for (const char c : v) {
      if (c == '"' || c == '\\') j += '\\', j += c;
      else if (static_cast<unsigned char>(c) < 0x20) {
        char u[8];
        std::snprintf(u, sizeof u, "\\u%04x", static_cast<unsigned char>(c));
        j += u;
      } else j += c;
    }
    j += "\"";
  };
  str("text", event_text(e));
  switch (e.kind) {
    case EventKind::trip:
      str("interlock", interlock_of(e.subject));
      j += ",\"value_si\":" + number(e.value) + ",\"limit_si\":" + number(e.limit) + ",\"index\":" + std::to_string(e.index);
      break;
    case EventKind::state:
      str("from", names(e.from));
      str("to", names(e.to));
      break;
    case EventKind::device_up:
    case EventKind::device_down: str("device", device_name(e.subject)); break;
    case EventKind::latch_cleared:
    case EventKind::fault: str("latched", interlock_names(e.from)); break;
    case EventKind::config:
    case EventKind::plan: str("fnv1a64", hash_text(e.hash)); break;
    case EventKind::lost: j += ",\"lost\":" + number(e.value); break;
    case EventKind::setup:
      str("action", setup_action_name(e.subject));
      j += ",\"value_si\":" + number(e.value) + ",\"index\":" + std::to_string(e.index);
      if (e.hash) str("fnv1a64", hash_text(e.hash));
      break;
    default: break;
  }
  return j + "}";
}

}  // namespace pcnl::telemetry
