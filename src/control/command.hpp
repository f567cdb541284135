// The control socket's line commands (pcnl-step and scripts talk to pcnld with these):
//   status · step · hold · resume · abort · estop · reset · select-path N · record start|stop ·
//   activate (re-activate a device that reconnected)
// One command per line, ASCII, at most kMaxLine characters. Parsing never allocates; a bad line
// gets an error text that names what was wrong and what was expected, and changes nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace pcnl::control {

inline constexpr std::size_t kMaxLine = 128;

enum class CommandKind : std::uint8_t { status, step, hold, resume, abort, estop, reset, select_path, record_start, record_stop, activate };
const char* name(CommandKind k);

struct Command {
  CommandKind kind = CommandKind::status;
  std::int32_t arg = 0;  ///< select-path: the candidate index
};

struct Parsed {
  bool ok = false;
  Command command;
  std::array<char, 192> error{};  ///< "error: …" when !ok
};

Parsed parse_command(std::string_view line) noexcept;

}  // namespace pcnl::control
