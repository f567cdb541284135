// The control socket's line commands (pcnl-step and scripts talk to pcnld with these):
//   status · step · hold · resume · abort · estop · reset · select-path N · record start|stop
//   · activate (re-activate a device that reconnected)
//   · load-plan FILE (a pcnl-plan path file, re-checked and prepared off the loop; Standby only)
//   · sim ACTION… (a simulated box's devices: pedal, e-stop, faults; hal::World::act();
//     `sim touch NAME [K]`: the simulated operator brings the tip to a divot or fiducial)
//   · setup · calibrate VERB… · register VERB… · jog tip DX DY DZ | jog tilt A B
//     (Setup: specs/registration.md §7; the words after the first carried as text, the verb and
//     the count of its arguments checked here, their values by the controller)
// One command per line, ASCII, at most kMaxLine characters. Parsing never allocates; a bad line
// gets an error text that names what was wrong and what was expected, and changes nothing.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

namespace pcnl::control {

inline constexpr std::size_t kMaxLine = 128;

enum class CommandKind : std::uint8_t {
  status,
  step,
  hold,
  resume,
  abort,
  estop,
  reset,
  select_path,
  record_start,
  record_stop,
  activate,
  sim,
  load_plan,
  setup,
  calibrate,  ///< text: "add", "drop 3", "solve", "show --json", "save FILE", "use FILE", …
  reg,        ///< `register …`; text: "touch F1", "solve", "verify C1", …
  jog,        ///< text: "tip 1 0 -2" (mm, base) or "tilt 5 0" (deg)
};
const char* name(CommandKind k);

/// The longest `sim` action text (hal::World::act's names are far shorter).
inline constexpr std::size_t kMaxSimAction = 63;
/// The longest text a command carries (a load-plan file name fits in a line).
inline constexpr std::size_t kMaxText = kMaxLine;

struct Command {
  CommandKind kind = CommandKind::status;
  std::int32_t arg = 0;  ///< select-path: the candidate index; load-plan, calibrate, register: the console's stage
  /// sim: the action as typed, its words joined by one space ("pedal release"), NUL-ended. The
  /// parser does not judge it: the world that acts knows its actions (hal/world.hpp), so adding
  /// one there needs no change here. load-plan: the file name as typed (one word).
  std::array<char, kMaxText + 1> text{};
};

struct Parsed {
  bool ok = false;
  Command command;
  std::array<char, 320> error{};  ///< "error: …" when !ok
};

Parsed parse_command(std::string_view line) noexcept;

}  // namespace pcnl::control
