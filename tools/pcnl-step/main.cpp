// pcnl-step: the phase-stepping console for pcnld — interactive (GNU readline) on a terminal,
// a batch of commands from the arguments or from stdin otherwise.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "tools/common/cli.hpp"
#include "tools/pcnl-step/connection.hpp"
#include "tools/pcnl-step/console.hpp"
#include "tools/pcnl-step/interactive.hpp"

namespace {

using namespace pcnl;
using step::Outcome;

const char* kUsage = R"(pcnl-step — step the controller (pcnld) through the procedure's phases

usage:
  pcnl-step [--socket PATH] [--timeout S]             interactive console (stdin is a terminal)
  pcnl-step [OPTIONS] COMMAND [COMMAND ...]           run each argument as one command line
  pcnl-step [OPTIONS] < FILE                          one command per line (blank and # lines skipped)

commands (sent to pcnld after a local check of the grammar):
  step · hold · resume · abort · estop · reset · activate · select-path N · record start|stop
  load-plan FILE               follow this pcnl-plan path file (only in Standby): pcnld re-checks it
                               against the box's scenario and prepares its route (tens of ms;
                               a relative FILE is made absolute here), then select-path N
  sim ACTION                   act on a simulated box's devices to practise recovery, e.g.
                               sim pedal release, sim estop press (the console's `help` lists them);
                               a box with real devices refuses them
console commands:
  status                       state path, mode, why the next step is blocked, latched interlocks,
                               devices (lifecycle, read status, sample age, error), live figures
  watch [SECONDS]              the live status every 0.2 s until Enter, Ctrl-C or SECONDS
  wait STATE [TIMEOUT_S]       poll status every 50 ms until the state path contains STATE
                               (default timeout 60 s)
  help · quit · exit

options:
  --socket PATH   pcnld's control socket (default /run/pcnl/pcnld.sock)
  --timeout S     connect and reply timeout in seconds (default 5)
  --json          print the raw reply lines (status as one line of JSON)
  --keep-going    batch: run the remaining commands after a refused or failed one

Each reply is printed as pcnld sends it: "ok ...", "refused: why" or "error: what".

exit status: 0 every command ok; 1 one was refused, rejected, malformed or a wait timed out (the
batch stops there unless --keep-going); 2 bad usage; 3 pcnld could not be reached, closed the
connection or did not reply within --timeout (the batch always stops there).

examples:
  pcnl-step                                                   the interactive console
  pcnl-step status
  pcnl-step --socket out/pcnld.sock step "wait AwaitIncision 30" step
  pcnl-step --json status
  pcnl-step watch 10
  printf 'select-path 3\nstep\nwait Teleop 20\n' | pcnl-step --keep-going
  pcnl-step "load-plan /var/lib/pcnl/plans/patient-0042/path.toml" "select-path 68"
)";

constexpr const char* kDefaultSocket = "/run/pcnl/pcnld.sock";

/// Options (with the values of --socket and --timeout) apart from the command lines.
struct Split {
  std::vector<char*> options;
  std::vector<std::string> commands;
};

Split split(int argc, char** argv) {
  Split s;
  s.options.push_back(argv[0]);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--", 0) != 0) {
      s.commands.push_back(a);
      continue;
    }
    s.options.push_back(argv[i]);
    if ((a == "--socket" || a == "--timeout") && i + 1 < argc) s.options.push_back(argv[++i]);
  }
  return s;
}

bool color_terminal() {
  const char* term = std::getenv("TERM");
  return isatty(STDOUT_FILENO) && !std::getenv("NO_COLOR") && term && std::strcmp(term, "dumb") != 0;
}

/// Runs each line that `next` yields; stops at the first failure unless keep_going, always at an
/// unreachable daemon. `left` says how many lines remain (-1: unknown, stdin), for the note.
template <typename Next, typename Left>
int batch(step::Console& console, bool keep_going, Next next, Left left) {
  int status = 0, number = 0;
  std::string line;
  while (next(line)) {
    ++number;
    const std::vector<std::string> w = step::words(line);
    if (w.empty() || w[0][0] == '#') continue;
    const Outcome o = console.run(line);
    if (o == Outcome::quit) break;
    if (o == Outcome::unreachable) return 3;
    if (o != Outcome::failed) continue;
    status = 1;
    if (keep_going) continue;
    const int n = left();
    if (n != 0) {
      std::fprintf(stderr, "pcnl-step: stopped at %s %d ('%s'); %s not run (--keep-going runs %s)\n", n < 0 ? "line" : "command",
                   number, line.c_str(), n < 0 ? "the rest was" : (std::to_string(n) + (n == 1 ? " was" : " were")).c_str(),
                   n == 1 ? "it" : "them");
    }
    return 1;
  }
  return status;
}

int body(int argc, char** argv) {
  const Split sp = split(argc, argv);
  const cli::Args args(static_cast<int>(sp.options.size()), const_cast<char**>(sp.options.data()), 1, {"socket", "timeout"},
                       {"json", "keep-going"});
  const double timeout = args.number_or("timeout", 5.0);
  if (!(timeout > 0.0 && timeout <= 3600.0))
    throw cli::UsageError("--timeout: expected seconds in (0, 3600], found " + cli::num(timeout));
  const std::string path = args.value_or("socket", kDefaultSocket);
  step::SocketClient link(path, timeout, timeout);

  step::ConsoleOptions opt;
  opt.json = args.flag("json");
  opt.color = color_terminal() && !opt.json;
  opt.redraw = isatty(STDOUT_FILENO) && !opt.json;
  opt.socket_path = path;

  if (sp.commands.empty() && isatty(STDIN_FILENO)) return step::run_interactive(link, opt);
  if (!sp.commands.empty()) {
    opt.stop_fd = isatty(STDIN_FILENO) ? STDIN_FILENO : -1;  // Enter stops watch and wait
    step::Console console(link, opt, stdout, stderr);
    std::size_t i = 0;
    return batch(
        console, args.flag("keep-going"),
        [&](std::string& line) {
          if (i >= sp.commands.size()) return false;
          line = sp.commands[i++];
          return true;
        },
        [&] { return static_cast<int>(sp.commands.size() - i); });
  }
  step::Console console(link, opt, stdout, stderr);
  return batch(
      console, args.flag("keep-going"), [](std::string& line) { return static_cast<bool>(std::getline(std::cin, line)); },
      [] { return -1; });
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_main(
      "pcnl-step", kUsage, argc, argv, [&] { return body(argc, argv); }, false);
}
