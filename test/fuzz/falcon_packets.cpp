// libFuzzer target for the Falcon's packet reader and decoders: any byte stream, split at
// any point, resynchronises on '<' and yields only framed packets; decoding them never reads
// out of bounds. `make fuzz` runs it; `make test` runs a deterministic version
// (test_falcon.cpp, TheReaderResynchronisesOnGarbageAndMisalignment).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "src/falcon/packet.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pcnl::falcon;
  PacketReader r;
  const std::size_t cut = size > 0 ? data[0] % (size + 1) : 0;
  r.feed(data, cut);
  Packet p;
  for (int pass = 0; pass < 2; ++pass) {
    while (r.next(p)) {
      if (p[0] != '<' || p[15] != '>') std::abort();
      Status s;
      Command c;
      decode_status(p, s);
      decode_command(p, c);
    }
    r.feed(data + cut, size - cut);
  }
  return 0;
}
