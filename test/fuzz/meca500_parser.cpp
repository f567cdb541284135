// libFuzzer target for the Meca500 parsers, both directions: any byte string, split at any
// point, goes through the frame splitter, the command parser, the reply parser and the client
// state without a crash, an out-of-bounds read or a frame over the limit. `make fuzz` runs it
// under libFuzzer; `make test` runs a deterministic version (test_meca500_codec.cpp).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "src/meca500/client.hpp"
#include "src/meca500/codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pcnl::meca500;
  const char* p = reinterpret_cast<const char*>(data);
  const std::size_t cut = size > 0 ? data[0] % (size + 1) : 0;
  for (bool newline : {false, true}) {
    FrameSplitter s(newline);
    for (const auto& [a, n] : {std::pair{p, cut}, std::pair{p + cut, size - cut}}) {
      std::size_t off = 0;
      while (off < n) {
        off += s.feed(a + off, n - off);
        std::string_view f;
        for (auto st = s.next(f); st != FrameSplitter::Status::need_more; st = s.next(f)) {
          if (st == FrameSplitter::Status::frame && f.size() > kMaxFrame) std::abort();  // a dropped frame may be long
          Command c;
          parse_command(f, c);
          if (c.argc > kMaxArgs) std::abort();
          int code;
          std::string_view pl;
          parse_reply(f, code, pl);
          double v[8];
          parse_numbers(pl, v, 8);
        }
      }
    }
  }
  static ClientState client;  // state across inputs, as a long-lived connection
  client.feed(p, size, 0);
  return 0;
}
