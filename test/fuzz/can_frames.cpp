// libFuzzer target for the CAN safety-node decoders: any 16-byte-aligned stream of frame
// images (identifier, DLC, data) goes through the TPDO1, RPDO1 and EMCY decoders without a
// crash or an out-of-bounds read. `make fuzz` runs it; `make test` runs a deterministic
// version (test_can_protocol.cpp, RandomFramesNeverBreakTheDecoders).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "src/can/safety_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pcnl::can;
  const NodeIds ids;
  for (std::size_t at = 0; at + 13 <= size; at += 13) {
    Frame f;
    std::memcpy(&f.id, data + at, 4);
    f.len = data[at + 4];  // any value, valid or not
    std::memcpy(f.data.data(), data + at + 5, 8);
    if (at % 26 == 0) f.id = ids.tpdo1();
    SafetyStatus s;
    HostCommand c;
    Emcy e;
    decode_tpdo1(ids, f, s);
    decode_rpdo1(ids, f, c);
    decode_emcy(ids, f, e);
  }
  return 0;
}
