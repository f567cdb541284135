// libFuzzer target for the control socket's line commands (src/control/command.hpp): any line
// parses into one command or is refused with an "error: …" text, both NUL-terminated inside
// their fixed buffers, never a crash or an out-of-bounds read (the parser runs on pcnld's
// control thread, without allocation). The input is tried whole and split at every newline,
// as the socket reader splits it. `make test` replays test/fuzz/regressions/control_commands/.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "src/control/command.hpp"

namespace {

using namespace pcnl::control;

template <std::size_t N>
bool terminated(const std::array<char, N>& a) {
  return std::memchr(a.data(), '\0', N) != nullptr;
}

void check(std::string_view line) {
  const Parsed p = parse_command(line);
  if (!terminated(p.error) || !terminated(p.command.text)) std::abort();
  if (!p.ok) {
    if (std::strncmp(p.error.data(), "error: ", 7) != 0) std::abort();  // a refusal says so
    return;
  }
  if (p.error[0] != '\0') std::abort();  // an accepted line carries no error
  if (static_cast<int>(p.command.kind) > static_cast<int>(CommandKind::load_plan)) std::abort();
  if (name(p.command.kind) == nullptr) std::abort();
  if (p.command.kind == CommandKind::select_path && p.command.arg < 0) std::abort();
  if (p.command.kind == CommandKind::sim && p.command.text[0] == '\0') std::abort();  // an action was named
  if (p.command.kind == CommandKind::load_plan && p.command.text[0] == '\0') std::abort();  // a file was named
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  check(all);
  for (std::size_t a = 0; a <= all.size();) {
    const std::size_t z = std::min(all.find('\n', a), all.size());
    check(all.substr(a, z - a));
    a = z + 1;
  }
  return 0;
}
