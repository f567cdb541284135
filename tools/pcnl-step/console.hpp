// The stepping console's commands, shared by the interactive and the batch mode. Each console
// line is one of:
//   status                       the daemon's status, pretty (raw with --json)
//   watch [SECONDS]              the live status every 0.2 s until Enter, Ctrl-C or SECONDS
//   wait STATE-PART [TIMEOUT_S]  status every 50 ms until the state path contains STATE-PART
//   help · quit · exit
//   anything else                checked with control::parse_command, then sent as it is
// A line the grammar rejects gets its "error: …" here, without a round trip. Replies and
// outcomes go to `out`, problems with the link to `err`.
#pragma once

#include <csignal>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "tools/pcnl-step/connection.hpp"
#include "tools/pcnl-step/status.hpp"

namespace pcnl::step {

enum class Outcome : std::uint8_t {
  ok,           ///< accepted (or a console command that succeeded)
  failed,       ///< refused, error, malformed reply, rejected locally, wait timed out
  unreachable,  ///< could not talk to the daemon (connect, closed, no reply in time)
  quit,         ///< quit / exit
};

struct ConsoleOptions {
  bool json = false;                                      ///< print raw reply lines
  bool color = false;                                     ///< ANSI emphasis in the status view
  bool redraw = false;                                    ///< `out` is a terminal: watch redraws the full view in place
  bool narrate = false;                                   ///< wait prints each state it passes through (interactive)
  int stop_fd = -1;                                       ///< a terminal where Enter stops watch and wait; -1: none
  const volatile std::sig_atomic_t* interrupt = nullptr;  ///< set by SIGINT: stop watch and wait
  std::string socket_path;                                ///< for hints
};

class Console {
 public:
  static constexpr int kWatchPeriodMs = 200;
  static constexpr int kWaitPeriodMs = 50;
  static constexpr double kDefaultWaitS = 60.0;

  Console(Transport& link, ConsoleOptions opt, std::FILE* out, std::FILE* err);

  /// Runs one console line (leading and trailing blanks ignored).
  Outcome run(const std::string& line);

  /// Asks for the status quietly (for the prompt): the state path, "disconnected" when the
  /// daemon cannot be reached, "status unreadable" when the reply is malformed or refused.
  std::string probe_state();

 private:
  Outcome show_status();
  Outcome watch(const std::vector<std::string>& args);
  Outcome wait(const std::vector<std::string>& args);
  Outcome send(const std::string& line);
  Outcome help();

  /// One status request: the outcome and, when ok, the status. Prints link problems and
  /// refusals; `raw` gets the reply line.
  Outcome fetch(Status& s, std::string& raw);
  /// Sleeps up to `ms`; true when the operator asked to stop (Enter on stop_fd, Ctrl-C).
  bool pause(int ms);
  bool interrupted() const { return opt_.interrupt && *opt_.interrupt; }
  void say(const std::string& line);      ///< one line to `out`
  void problem(const std::string& line);  ///< one line to `err`, prefixed "pcnl-step: "

  Transport& link_;
  ConsoleOptions opt_;
  std::FILE* out_;
  std::FILE* err_;
};

/// The words tab completion offers first, in order.
const std::vector<std::string>& console_commands();
/// Splits a line at blanks.
std::vector<std::string> words(const std::string& line);
/// Completions of the word after `before` ("sim" or "sim pedal"), from hal::kWorldActions.
std::vector<std::string> sim_completions(const std::vector<std::string>& before);
/// The help text, several lines.
std::string console_help();

}  // namespace pcnl::step
