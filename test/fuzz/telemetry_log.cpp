// libFuzzer target for the telemetry log reader (src/telemetry/record.hpp parse_log): any byte
// string is either refused at its header with std::runtime_error naming the file, or read up to
// its first bad record, with the records returned, the good bytes and the end state agreeing
// (clean only when every byte was a good record; a problem text exactly when it is not). Each
// input is read twice: as it is, and "repaired" (a valid header keeping the input's start time,
// and every whole record's checksum recomputed) so that the fuzzer reaches the record decoder,
// the sequence and magic checks and the torn-tail logic behind the CRCs. `make test` replays
// test/fuzz/regressions/telemetry_log/.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include "src/telemetry/record.hpp"

namespace {

using namespace pcnl::telemetry;

void check(const std::uint8_t* data, std::size_t size) {
  LogContents c;
  try {
    c = parse_log(data, size, "fuzz.log");
  } catch (const std::runtime_error& e) {
    if (std::string(e.what()).rfind("fuzz.log: ", 0) != 0) std::abort();
    return;
  }
  if (c.good_bytes != kHeaderBytes + c.records.size() * kRecordBytes || c.good_bytes > size) std::abort();
  if ((c.end == LogEnd::clean) != (c.good_bytes == size)) std::abort();
  if ((c.end == LogEnd::clean) != c.problem.empty()) std::abort();
}

std::vector<std::uint8_t> repaired(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> v(data, data + size);
  if (v.size() < kHeaderBytes) v.resize(kHeaderBytes);
  std::int64_t start_ns;
  std::memcpy(&start_ns, v.data() + 16, sizeof start_ns);
  encode_header(start_ns, v.data());
  for (std::size_t at = kHeaderBytes; v.size() - at >= kRecordBytes; at += kRecordBytes) {
    const std::uint32_t crc = crc32(v.data() + at + 4, 4 + kPayloadBytes);
    std::memcpy(v.data() + at + 8 + kPayloadBytes, &crc, sizeof crc);  // little-endian host, as the writer
  }
  return v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  check(data, size);
  const std::vector<std::uint8_t> r = repaired(data, size);
  check(r.data(), r.size());
  return 0;
}
