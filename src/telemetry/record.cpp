#include "src/telemetry/record.hpp"

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>

#include "src/safety/interlock.hpp"
#include "src/telemetry/bytes.hpp"
#include "src/telemetry/event.hpp"

namespace pcnl::telemetry {

namespace {

constexpr char kFileMagic[8] = {'P', 'C', 'N', 'L', 'L', 'O', 'G', '\0'};

struct CrcTable {
  std::uint32_t t[256];
  constexpr CrcTable() : t() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
  }
};
constexpr CrcTable kCrc;

using bytes::Get;
using bytes::Put;

void decode_payload(const std::uint8_t* in, TickRecord& r) {
  Get g{in};
  r.t_ns = g.u<std::int64_t>();
  r.tick = g.u<std::uint64_t>();
  r.state = g.u<std::uint32_t>();
  r.interlocks = g.u<std::uint32_t>();
  r.tick_ns = g.u<std::uint32_t>();
  r.flags = g.u<std::uint16_t>();
  r.phase = g.u<std::uint8_t>();
  r.ik_status = g.u<std::uint8_t>();
  for (double& v : r.q_measured) v = g.d();
  for (double& v : r.q_command) v = g.d();
  for (double& v : r.tip) v = g.d();
  for (double& v : r.tip_target) v = g.d();
  for (double& v : r.device) v = g.d();
  for (double& v : r.force) v = g.d();
  r.rcm_deviation = g.d();
  r.tip_error = g.d();
  r.path_deviation = g.d();
  r.depth = g.d();
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc) noexcept {
  crc = ~crc;
  for (std::size_t i = 0; i < n; ++i) crc = kCrc.t[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

void encode_header(std::int64_t start_ns, std::uint8_t* out, std::uint32_t version) noexcept {
  std::memcpy(out, kFileMagic, 8);
  Put p{out + 8};
  p.u(version);
  p.u(static_cast<std::uint32_t>(kRecordBytes));
  p.u(start_ns);
  p.u(static_cast<std::uint32_t>(version >= 2 ? kEventBytes : 0));
  p.u(crc32(out, 28));
}

void encode(const TickRecord& r, std::uint32_t sequence, std::uint8_t* out) noexcept {
  Put p{out};
  p.u(kRecordMagic);
  p.u(sequence);
  p.u(r.t_ns);
  p.u(r.tick);
  p.u(r.state);
  p.u(r.interlocks);
  p.u(r.tick_ns);
  p.u(r.flags);
  p.u(r.phase);
  p.u(r.ik_status);
  for (double v : r.q_measured) p.d(v);
  for (double v : r.q_command) p.d(v);
  for (double v : r.tip) p.d(v);
  for (double v : r.tip_target) p.d(v);
  for (double v : r.device) p.d(v);
  for (double v : r.force) p.d(v);
  p.d(r.rcm_deviation);
  p.d(r.tip_error);
  p.d(r.path_deviation);
  p.d(r.depth);
  p.u(crc32(out + 4, 4 + kPayloadBytes));
}

namespace {

// The header's fields, checked; returns the version.
std::uint32_t read_header(const std::uint8_t* data, std::size_t n, const std::string& name, LogContents& c) {
  if (n < kHeaderBytes)
    throw std::runtime_error(name + ": not a pcnl log (" + std::to_string(n) + " bytes, shorter than the 32-byte header)");
  if (std::memcmp(data, kFileMagic, 8) != 0)
    throw std::runtime_error(name + ": not a pcnl log (bytes 0-7: expected \"PCNLLOG\")");
  Get g{data + 8};
  const auto version = g.u<std::uint32_t>(), rec = g.u<std::uint32_t>();
  c.start_ns = g.u<std::int64_t>();
  const auto event_bytes = g.u<std::uint32_t>();
  const auto crc = g.u<std::uint32_t>();
  if (crc != crc32(data, 28)) throw std::runtime_error(name + ": header checksum mismatch (bytes 28-31)");
  if (version < kOldestVersion || version > kVersion) {
    throw std::runtime_error(name + ": log version " + std::to_string(version) + " (bytes 8-11); this pcnl-log reads versions " +
                             std::to_string(kOldestVersion) + " to " + std::to_string(kVersion) +
                             (version > kVersion ? ": written by a newer pcnld, read it with that build's pcnl-log" : ""));
  }
  if (rec != kRecordBytes) {
    throw std::runtime_error(name + ": record size " + std::to_string(rec) + " bytes, expected " + std::to_string(kRecordBytes));
  }
  if (version >= 2 && event_bytes != kEventBytes) {
    throw std::runtime_error(name + ": event size " + std::to_string(event_bytes) + " bytes (bytes 24-27), expected " +
                             std::to_string(kEventBytes));
  }
  c.version = version;
  return version;
}

// One framed item at `at`: its size by its magic (a tick record, or an event from version 2 on),
// checked. Empty `why` when good.
std::size_t check_item(const std::uint8_t* r, std::size_t left, std::uint32_t version, std::uint32_t expect_seq, bool& event,
                       std::string& why) {
  if (left < 8) return event = false, why = "short", kRecordBytes;
  Get h{r};
  const auto magic = h.u<std::uint32_t>(), seq = h.u<std::uint32_t>();
  event = version >= 2 && magic == kEventMagic;
  const std::size_t size = event ? kEventBytes : kRecordBytes, payload = size - 12;
  if (magic != kRecordMagic && !event) return why = left < size ? "short" : "bad magic", size;
  if (left < size) return why = "short", size;
  Get t{r + 8 + payload};
  if (t.u<std::uint32_t>() != crc32(r + 4, 4 + payload)) why = "checksum mismatch";
  else if (seq != expect_seq) why = "sequence " + std::to_string(seq) + ", expected " + std::to_string(expect_seq);
  return size;
}

}  // namespace

LogContents parse_log(const std::uint8_t* data, std::size_t n, const std::string& name) {
  LogContents c;
  const std::uint32_t version = read_header(data, n, name, c);
  std::size_t at = kHeaderBytes;
  std::uint32_t seq = 0;
  while (at < n) {
    bool event = false;
    std::string why;
    const std::size_t size = check_item(data + at, n - at, version, seq, event, why);
    const std::string what = event ? "event" : "record";
    if (why == "short") {
      c.end = LogEnd::torn_tail;
      c.problem = "torn last " + what + " at byte " + std::to_string(at) + " (" + std::to_string(n - at) + " of " +
                  std::to_string(size) + " bytes): the writer stopped mid-record";
      break;
    }
    if (!why.empty()) {
      // A bad last record is what a power loss leaves when the file system kept its length but
      // not all of its bytes: torn. Anywhere else it is corruption.
      const bool last = n - at == size;
      c.end = last ? LogEnd::torn_tail : LogEnd::corrupt;
      c.problem = std::string(last ? "torn " : "corrupt ") + what + " " + std::to_string(seq) + " at byte " + std::to_string(at) +
                  ": " + why;
      break;
    }
    if (event) c.events.push_back(decode_event(data + at + 8));
    else {
      TickRecord tr;
      decode_payload(data + at + 8, tr);
      c.records.push_back(tr);
    }
    ++seq;
    at += size;
  }
  c.good_bytes = at;
  return c;
}

LogContents read_log(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file + ": cannot open");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_log(bytes.data(), bytes.size(), file);
}

const char* phase_name(std::uint8_t phase) noexcept {
  static constexpr const char* kNames[kPhaseCount] = {"none", "incision", "puncture", "navigation", "retraction"};
  return phase < kPhaseCount ? kNames[phase] : "?";
}

std::string interlock_names(std::uint32_t mask, const char* sep) {
  std::string s;
  for (int k = 0; k < 32; ++k) {
    if (!(mask & (std::uint32_t{1} << k))) continue;
    if (!s.empty()) s += sep;
    if (k < safety::kInterlockCount) s += safety::name(static_cast<safety::Interlock>(k));
    else s += "bit" + std::to_string(k);  // from a newer build: say which bit
  }
  return s;
}

std::string csv_header() {
  // Every figure's column names its unit (issue 17 point 7): programs and people read this file.
  return "t_s,tick,state,phase,flags,interlocks,tick_us,ik_status,"
         "q1_rad,q2_rad,q3_rad,q4_rad,q5_rad,q6_rad,qc1_rad,qc2_rad,qc3_rad,qc4_rad,qc5_rad,qc6_rad,"
         "tip_x_m,tip_y_m,tip_z_m,target_x_m,target_y_m,target_z_m,device_x_m,device_y_m,device_z_m,f_x_n,f_y_n,f_z_n,"
         "rcm_deviation_m,tip_error_m,path_deviation_m,depth_m,state_id,interlock_mask";
}

std::string csv_row(const TickRecord& r, StateNames names) {
  std::string s;
  char b[64];
  auto num = [&](double v) {
    std::snprintf(b, sizeof b, ",%.9g", v);
    s += b;
  };
  std::snprintf(b, sizeof b, "%.9f", static_cast<double>(r.t_ns) * 1e-9);
  s += b;
  s += "," + std::to_string(r.tick) + "," + names(r.state) + "," + phase_name(r.phase) + "," + std::to_string(r.flags) + "," +
       interlock_names(r.interlocks);
  num(r.tick_ns * 1e-3);
  s += "," + std::to_string(r.ik_status);
  for (double v : r.q_measured) num(v);
  for (double v : r.q_command) num(v);
  for (double v : r.tip) num(v);
  for (double v : r.tip_target) num(v);
  for (double v : r.device) num(v);
  for (double v : r.force) num(v);
  num(r.rcm_deviation), num(r.tip_error), num(r.path_deviation), num(r.depth);
  s += "," + std::to_string(r.state) + "," + std::to_string(r.interlocks);
  return s;
}

}  // namespace pcnl::telemetry
