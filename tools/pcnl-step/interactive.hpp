// pcnl-step's interactive mode (stdin is a terminal): a GNU readline prompt that shows the
// controller's state ("pcnl [Procedure/Incision/Approach]> ", kept current while idle), history
// in ~/.pcnl_history (bounded to kHistoryLines), tab completion of the commands, Ctrl-C clears
// the line (or stops watch/wait), Ctrl-D, quit or exit leave.
#pragma once

#include "tools/pcnl-step/connection.hpp"
#include "tools/pcnl-step/console.hpp"

namespace pcnl::step {

inline constexpr int kHistoryLines = 1000;

/// Runs the console until the operator leaves. Returns the exit status: 0, or 3 when the
/// daemon cannot be reached at the start (the reason on stderr).
int run_interactive(SocketClient& link, ConsoleOptions opt);

}  // namespace pcnl::step
