#include "tools/pcnl-step/interactive.hpp"

#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

// readline.h uses FILE without including <stdio.h>; it comes after <cstdio> on purpose.
#include <readline/history.h>
#include <readline/readline.h>

namespace pcnl::step {

namespace {

volatile std::sig_atomic_t g_interrupt = 0;
volatile std::sig_atomic_t g_resized = 0;
volatile std::sig_atomic_t g_leave = 0;  ///< SIGTERM, SIGHUP: leave with the terminal restored

extern "C" void on_sigint(int) { g_interrupt = 1; }
extern "C" void on_sigwinch(int) { g_resized = 1; }
extern "C" void on_leave(int) {
  g_leave = 1;
  g_interrupt = 1;
}

/// What readline's C callbacks reach: one session at a time.
struct Session {
  Console* console = nullptr;
  std::string history_file;  ///< "" when there is no $HOME
  std::string state;         ///< shown in the prompt
  bool done = false;
};
Session* g_session = nullptr;

std::string prompt_for(const std::string& state) { return "pcnl [" + state + "]> "; }

void set_state(Session& s, const std::string& state, bool redraw) {
  if (state == s.state) return;
  s.state = state;
  rl_set_prompt(prompt_for(state).c_str());
  if (redraw) rl_forced_update_display();
}

void remember(const Session& s, const std::string& line) {
  if (words(line).empty()) return;
  const HIST_ENTRY* last = history_length > 0 ? history_get(history_base + history_length - 1) : nullptr;
  if (last && line == last->line) return;
  add_history(line.c_str());
  if (!s.history_file.empty()) append_history(1, s.history_file.c_str());
}

/// Removing the handler from inside it keeps readline from showing the prompt once more.
void leave(Session& s) {
  s.done = true;
  rl_callback_handler_remove();
}

/// readline's line handler; runs with the terminal back in its normal mode, so watch and wait
/// see Enter as a line.
extern "C" void on_line(char* raw) {
  Session& s = *g_session;
  if (!raw) {  // Ctrl-D
    std::fputs("\n", stdout);
    leave(s);
    return;
  }
  const std::string line(raw);
  std::free(raw);
  remember(s, line);
  g_interrupt = 0;
  if (s.console->run(line) == Outcome::quit) {
    leave(s);
    return;
  }
  g_interrupt = 0;
  set_state(s, s.console->probe_state(), false);
}

/// Candidates for the word being completed, from the words before it.
std::vector<std::string> g_candidates;
std::size_t g_next = 0;

extern "C" char* next_candidate(const char* text, int state) {
  if (state == 0) g_next = 0;
  const std::size_t n = std::strlen(text);
  while (g_next < g_candidates.size()) {
    const std::string& c = g_candidates[g_next++];
    if (c.compare(0, n, text) == 0) return strdup(c.c_str());
  }
  return nullptr;
}

extern "C" char** complete(const char* text, int start, int) {
  rl_attempted_completion_over = 1;  // never file names
  const std::vector<std::string> before = words(std::string(rl_line_buffer, static_cast<std::size_t>(start)));
  if (before.empty()) g_candidates = console_commands();
  else if (before.size() == 1 && before[0] == "record") g_candidates = {"start", "stop"};
  else if (before[0] == "sim") g_candidates = sim_completions(before);
  else return nullptr;
  return rl_completion_matches(text, next_candidate);
}

void open_history(Session& s) {
  const char* home = std::getenv("HOME");
  if (!home || !*home) return;
  s.history_file = std::string(home) + "/.pcnl_history";
  using_history();
  stifle_history(kHistoryLines);
  if (read_history(s.history_file.c_str()) != 0) write_history(s.history_file.c_str());  // append_history needs the file
}

void install_signals() {
  struct sigaction sa {};
  sigemptyset(&sa.sa_mask);
  sa.sa_handler = on_sigint;  // no SA_RESTART: poll() returns EINTR and the loop looks at the flag
  sigaction(SIGINT, &sa, nullptr);
  sa.sa_handler = on_sigwinch;
  sigaction(SIGWINCH, &sa, nullptr);
  sa.sa_handler = on_leave;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGHUP, &sa, nullptr);
}

/// Ctrl-C at the prompt: drop the line being typed, as a shell does.
void clear_line() {
  rl_free_line_state();
  rl_replace_line("", 0);
  std::fputs("^C", stdout);
  rl_crlf();
  rl_on_new_line();
  rl_redisplay();
}

}  // namespace

int run_interactive(SocketClient& link, ConsoleOptions opt) {
  std::string problem;
  if (!link.connect(problem)) {
    std::fprintf(stderr, "pcnl-step: %s\n", problem.c_str());
    return 3;
  }
  opt.interrupt = &g_interrupt;
  opt.stop_fd = STDIN_FILENO;
  opt.narrate = true;
  Console console(link, opt, stdout, stderr);
  Session s;
  s.console = &console;
  g_session = &s;
  open_history(s);
  std::printf("pcnl-step: connected to pcnld at %s; 'help' lists the commands, Ctrl-D leaves\n", link.path().c_str());
  s.state = console.probe_state();

  rl_readline_name = "pcnl-step";
  rl_catch_signals = 0;  // ours: Ctrl-C clears the line or stops watch/wait
  rl_catch_sigwinch = 0;
  rl_attempted_completion_function = complete;
  install_signals();
  rl_callback_handler_install(prompt_for(s.state).c_str(), on_line);
  while (!s.done && !g_leave) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int r = ::poll(&p, 1, 1000);
    if (g_resized) {
      g_resized = 0;
      rl_resize_terminal();
    }
    if (r < 0) {
      if (errno != EINTR) break;
      if (g_interrupt) {
        g_interrupt = 0;
        clear_line();
      }
      continue;
    }
    if (r == 0) {
      // Idle: keep the prompt's state current, unless the daemon is gone (then the next line
      // the operator enters tries again, rather than this loop stalling on timeouts).
      if (s.state != "disconnected") set_state(s, console.probe_state(), true);
      continue;
    }
    rl_callback_read_char();
  }
  if (!s.done) rl_callback_handler_remove();
  if (!s.history_file.empty()) history_truncate_file(s.history_file.c_str(), kHistoryLines);
  g_session = nullptr;
  return 0;
}

}  // namespace pcnl::step
