// libFuzzer target for the Meca500 parsers, both directions: any byte string, split at any
// point, goes through the frame splitter, the command parser, the reply parser and the client
// state without a crash, an out-of-bounds read or a frame over the limit; and, robot side,
// through the emulated robot's command table, whose replies must be well-formed ASCII frames,
// whose [2097] echoes only a whole number it was given, and which refuses a SyncCmdQueue or a
// SetCheckpoint whose argument is not a whole number in range (issue 16: 1e300, nan, -1, 1.5
// were once answered as successes, one of them through an undefined float-to-int conversion).
// `make fuzz` runs it under libFuzzer with the sanitizers; `make test` replays the inputs under
// regressions/meca500_parser/ and runs a deterministic version (test_meca500_codec.cpp).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "src/meca500/client.hpp"
#include "src/meca500/codec.hpp"
#include "src/meca500/robot_model.hpp"

namespace {

using namespace pcnl::meca500;

/// The replies of the robot to one frame: each an ASCII "[code][payload]", a [2097] plain digits.
void check_replies(const std::string& out) {
  std::size_t a = 0;
  for (std::size_t z; (z = out.find('\0', a)) != std::string::npos; a = z + 1) {
    const std::string_view f(out.data() + a, z - a);
    int code = 0;
    std::string_view payload;
    if (!parse_reply(f, code, payload)) std::abort();
    for (const char ch : f) {
      if (static_cast<unsigned char>(ch) > 0x7F) std::abort();
    }
    if (code == 2097 || code == 3030) {
      if (payload.empty() || payload.size() > 10) std::abort();
      for (const char ch : payload) {
        if (ch < '0' || ch > '9') std::abort();
      }
    }
  }
  if (a != out.size()) std::abort();  // every frame terminated
}

/// SyncCmdQueue and SetCheckpoint take one whole number in range: anything else is a [1003]
/// (or a precondition's refusal), never a success.
void check_integer_commands(std::string_view frame, const std::string& out) {
  Command c;
  if (parse_command(frame, c) != ParseStatus::ok) return;
  const bool sync = c.is("synccmdqueue"), checkpoint = c.is("setcheckpoint");
  if (!sync && !checkpoint) return;
  const double hi = sync ? 4294967295.0 : 8191.0, lo = sync ? 0.0 : 1.0;
  const double x = c.args[0];
  const bool good = c.argc == 1 && c.args_ok && std::floor(x) == x && x >= lo && x <= hi;
  if (good) return;
  const bool refused = out.rfind("[1003]", 0) == 0 || out.rfind("[1005]", 0) == 0 || out.rfind("[1011]", 0) == 0;
  if (!refused) std::abort();
}

/// Every frame of the input, as commands, into one robot (homing instant, so that motion
/// commands are reached), with 1 ms between frames.
void drive_robot(const char* p, std::size_t size) {
  RobotConfig cfg;
  cfg.homing_time = 0;
  RobotModel robot(cfg);
  std::int64_t t = 1'000'000;
  std::string out;
  robot.connect(t, out);
  check_replies(out);
  FrameSplitter s(true);
  for (std::size_t off = 0; off < size;) {
    off += s.feed(p + off, size - off);
    std::string_view f;
    for (auto st = s.next(f); st != FrameSplitter::Status::need_more; st = s.next(f)) {
      if (st != FrameSplitter::Status::frame) continue;
      out.clear();
      robot.advance(t += 1000, out);
      check_replies(out);
      out.clear();
      robot.command(f, t, out);
      check_replies(out);
      check_integer_commands(f, out);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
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
  drive_robot(p, size);
  return 0;
}
