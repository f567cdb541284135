#include "tools/pcnl-step/console.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <filesystem>

#include "hal/world.hpp"
#include "src/control/command.hpp"

namespace pcnl::step {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Milliseconds until `deadline`, rounded up: a sleep of that long never ends before it (a
/// rounded-down 0 would make the last millisecond a busy loop).
int left_ms(Clock::time_point deadline) {
  const auto us = std::chrono::duration_cast<std::chrono::microseconds>(deadline - Clock::now()).count();
  return us > 0 ? static_cast<int>((us + 999) / 1000) : 0;
}

Clock::time_point after(double s) { return Clock::now() + std::chrono::microseconds(static_cast<std::int64_t>(s * 1e6)); }

/// A positive, finite number of seconds up to a day.
bool parse_seconds(const std::string& text, double& v) {
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  return r.ec == std::errc() && r.ptr == text.data() + text.size() && std::isfinite(v) && v > 0.0 && v <= 86400.0;
}

std::string secs(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

bool starts(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

std::string blocked(const Status& s) { return s.why_not.empty() ? "next step ready" : "next step blocked: " + s.why_not; }

}  // namespace

const std::vector<std::string>& console_commands() {
  static const std::vector<std::string> k = {"status", "step",     "hold",        "resume",    "abort",  "estop",
                                             "reset",  "activate", "select-path", "load-plan", "record", "sim",
                                             "watch",  "wait",     "help",        "quit",      "exit"};
  return k;
}

std::vector<std::string> sim_completions(const std::vector<std::string>& before) {
  // From the world's own list ("pedal press|release, drop-arm, …"), so a new action shows here too.
  std::vector<std::string> out;
  const std::string all = hal::kWorldActions;
  for (std::size_t b = 0; b < all.size();) {
    std::size_t e = all.find(", ", b);
    if (e == std::string::npos) e = all.size();
    const std::vector<std::string> w = words(all.substr(b, e - b));
    b = e + 2;
    if (w.empty()) continue;
    if (before.size() == 1) {
      out.push_back(w[0]);
    } else if (before.size() == 2 && before[1] == w[0] && w.size() > 1) {
      for (std::size_t at = 0; at <= w[1].size();) {
        const std::size_t bar = std::min(w[1].find('|', at), w[1].size());
        out.push_back(w[1].substr(at, bar - at));
        at = bar + 1;
      }
    }
  }
  return out;
}

std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      if (!cur.empty()) out.push_back(cur), cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string console_help() {
  return std::string(
             "commands sent to pcnld (checked here first):\n"
             "  step                  advance to the next phase (refused with the reason when blocked)\n"
             "  hold | resume         hold the robot where it is / carry on\n"
             "  abort                 abort the procedure (inside the body: retract along the route, or say why not)\n"
             "  estop | reset         software emergency stop / reset after a fault\n"
             "  activate              re-activate a device that reconnected (the arm after its link came back)\n"
             "  select-path N         choose planned candidate path N\n"
             "  load-plan FILE        follow this pcnl-plan path file (Standby only; re-checked against the box's\n"
             "                        scenario and its route prepared, tens of ms; then select-path N)\n"
             "  record start|stop     telemetry recording\n"
             "  setup                 Standby → Setup: tool calibration, registration, verification\n"
             "  calibrate VERB        start | add | drop N | clear | solve | show [--json] | save [FILE] | use FILE |\n"
             "                        invalidate (pivot poses with the tip seated in the divot)\n"
             "  register VERB         touch NAME | goto NAME | drop NAME | solve | verify [NAME] | show [--json] |\n"
             "                        save [FILE] | use FILE (fiducials touched with the calibrated tip; goto: after\n"
             "                        3 touches, to 5 mm from NAME's predicted place; in Setup the Falcon moves the tool too)\n"
             "  jog tip DX DY DZ      move the tip in the base frame, mm (Setup, ≤ 5 mm, setup speed)\n"
             "  jog tilt A B          tilt the tool about the tip, deg (Setup, ≤ 5°)\n"
             "  sim ACTION            a simulated box's devices, to practise recovery (a real box refuses):\n"
             "                        ") +
         hal::kWorldActions +
         "\n"
         "console commands:\n"
         "  status                state, why the next step is blocked, interlocks, devices, live figures\n"
         "  watch [SECONDS]       redraw the live status every 0.2 s until Enter, Ctrl-C or SECONDS\n"
         "  wait STATE [TIMEOUT]  poll every 50 ms until the state path contains STATE (default 60 s)\n"
         "  help, quit, exit (or Ctrl-D)\n";
}

Console::Console(Transport& link, ConsoleOptions opt, std::FILE* out, std::FILE* err)
    : link_(link), opt_(std::move(opt)), out_(out), err_(err) {}

void Console::say(const std::string& line) {
  std::fprintf(out_, "%s\n", line.c_str());
  std::fflush(out_);
}

void Console::problem(const std::string& line) {
  std::fflush(out_);
  std::fprintf(err_, "pcnl-step: %s\n", line.c_str());
  std::fflush(err_);
}

Outcome Console::run(const std::string& line) {
  const std::vector<std::string> w = words(line);
  if (w.empty() || w[0][0] == '#') return Outcome::ok;
  const std::vector<std::string> args(w.begin() + 1, w.end());
  if (w[0] == "quit" || w[0] == "exit") return Outcome::quit;
  if (w[0] == "help") return help();
  if (w[0] == "watch") return watch(args);
  if (w[0] == "wait") return wait(args);
  if (w[0] == "status" && args.empty()) return show_status();
  return send(line);
}

Outcome Console::help() {
  std::fputs(console_help().c_str(), out_);
  std::fflush(out_);
  return Outcome::ok;
}

Outcome Console::send(const std::string& line) {
  const control::Parsed p = control::parse_command(line);
  if (!p.ok) {
    say(p.error.data());
    return Outcome::failed;
  }
  const std::vector<std::string> w = words(line);
  std::string clean;
  for (const std::string& s : w) clean += (clean.empty() ? "" : " ") + s;
  const bool file_verb = (p.command.kind == control::CommandKind::calibrate || p.command.kind == control::CommandKind::reg) &&
                         w.size() == 3 && (w[1] == "save" || w[1] == "use");
  if (file_verb && !std::filesystem::path(w[2]).is_absolute()) {
    clean = w[0] + " " + w[1] + " " + std::filesystem::absolute(w[2]).lexically_normal().string();
    if (clean.size() > control::kMaxLine) {
      say("error: " + w[0] + " " + w[1] + ": the absolute file name is longer than a command line (" +
          std::to_string(control::kMaxLine) + " characters)");
      return Outcome::failed;
    }
  }
  if (p.command.kind == control::CommandKind::load_plan && !std::filesystem::path(w[1]).is_absolute()) {
    // pcnld resolves nothing against its own working directory: the file as this shell means it.
    clean = "load-plan " + std::filesystem::absolute(w[1]).lexically_normal().string();
    if (clean.size() > control::kMaxLine) {
      say("error: load-plan: " + clean.substr(10) + " is longer than a command line (" + std::to_string(control::kMaxLine) +
          " characters)");
      return Outcome::failed;
    }
  }
  const Exchange x = link_.request(clean);
  if (!x.notice.empty()) problem("note: " + x.notice + "; connected again to send '" + clean + "'");
  if (x.delivery != Delivery::replied) {
    problem(x.problem);
    return Outcome::unreachable;
  }
  say(x.reply);
  if (x.reply == "ok" || starts(x.reply, "ok ")) return Outcome::ok;
  if (starts(x.reply, "error: not authorised")) {
    problem("this user may not command the robot: ask for it to be added to the group of " + opt_.socket_path +
            " (ls -l shows it), then log in again");
  } else if (!starts(x.reply, "refused:") && !starts(x.reply, "error:")) {
    problem("unexpected reply; expected 'ok ...', 'refused: ...' or 'error: ...'");
  }
  return Outcome::failed;
}

Outcome Console::fetch(Status& s, std::string& raw) {
  const Exchange x = link_.request("status");
  if (x.delivery != Delivery::replied) {
    problem(x.problem);
    return Outcome::unreachable;
  }
  raw = x.reply;
  StatusResult r = parse_status_reply(x.reply);
  if (!r.ok) {
    say(r.refused ? r.error : "error: " + r.error);
    return Outcome::failed;
  }
  s = std::move(r.status);
  return Outcome::ok;
}

std::string Console::probe_state() {
  const Exchange x = link_.request("status");
  if (x.delivery != Delivery::replied) return "disconnected";
  const StatusResult r = parse_status_reply(x.reply);
  return r.ok ? r.status.state : "status unreadable";
}

Outcome Console::show_status() {
  Status s;
  std::string raw;
  const Outcome o = fetch(s, raw);
  if (o != Outcome::ok) return o;
  if (opt_.json) {
    say(raw);
  } else {
    std::fputs(format_status(s, {opt_.color}).c_str(), out_);
    std::fflush(out_);
  }
  return Outcome::ok;
}

bool Console::pause(int ms) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(ms);
  for (;;) {
    if (interrupted()) {
      std::fputs("\n", out_);  // after the terminal's "^C"
      return true;
    }
    const int left = left_ms(deadline);
    if (left <= 0) return false;
    pollfd p{opt_.stop_fd, POLLIN, 0};
    const int r = ::poll(&p, opt_.stop_fd >= 0 ? 1 : 0, left);
    if (r <= 0) continue;  // timed out (the deadline check ends it) or a signal (the flag check)
    char b[256];
    if (::read(opt_.stop_fd, b, sizeof b) > 0) return true;
    opt_.stop_fd = -1;  // end of input: there is no stop key any more
  }
}

Outcome Console::watch(const std::vector<std::string>& args) {
  double duration = 0.0;
  if (args.size() > 1 || (args.size() == 1 && !parse_seconds(args[0], duration))) {
    say("error: watch: expected an optional duration in seconds (up to 86400), e.g. watch 10; found '" +
        (args.empty() ? "" : args[0]) + (args.size() > 1 ? " ..." : "") + "'");
    return Outcome::failed;
  }
  if (duration == 0.0 && opt_.stop_fd < 0 && !opt_.interrupt) {
    say("error: watch: give a duration (watch SECONDS): there is no terminal to press Enter on");
    return Outcome::failed;
  }
  const auto t0 = Clock::now();
  const auto end = duration > 0.0 ? after(duration) : Clock::time_point::max();
  const auto period = std::chrono::milliseconds(kWatchPeriodMs);
  int drawn = 0;  // lines of the last redraw, to move back over
  for (int k = 1;; ++k) {
    Status s;
    std::string raw;
    const Outcome o = fetch(s, raw);
    if (o != Outcome::ok) return o;
    if (opt_.json) {
      say(raw);
    } else if (opt_.redraw) {
      std::string view = format_status(s, {opt_.color}) + "watching every 0.2 s: Enter or Ctrl-C stops";
      if (duration > 0.0) view += " (" + secs(left_ms(end) / 1000.0) + " left)";
      view += "\n";
      if (drawn > 0) std::fprintf(out_, "\033[%dA\r\033[J", drawn);
      std::fputs(view.c_str(), out_);
      std::fflush(out_);
      drawn = count_lines(view);
    } else {
      say(format_live_line(s));
    }
    // Samples on a fixed grid from the start (no drift from the time a request takes).
    const auto next = t0 + k * period;
    if (next > end || pause(left_ms(next))) return Outcome::ok;
  }
}

Outcome Console::wait(const std::vector<std::string>& args) {
  double timeout = kDefaultWaitS;
  if (args.empty() || args.size() > 2 || (args.size() == 2 && !parse_seconds(args[1], timeout))) {
    say("error: wait: expected a state (or part of its path) and an optional timeout in seconds, e.g. wait AwaitIncision 30");
    return Outcome::failed;
  }
  const std::string& want = args[0];
  const auto t0 = Clock::now();
  const auto deadline = after(timeout);
  std::string seen;
  for (;;) {
    Status s;
    std::string raw;
    const Outcome o = fetch(s, raw);
    if (o != Outcome::ok) return o;
    // `wait still`: the Setup tool at rest long enough to record a pose or a touch.
    const bool reached = want == "still" ? raw.find("\"still\":true") != std::string::npos : s.state.find(want) != std::string::npos;
    if (reached) {
      if (opt_.json) say(raw);
      else if (want == "still") say("ok wait: still (may record) after " + secs(since(t0)));
      else say("ok wait: " + s.state + " after " + secs(since(t0)));
      return Outcome::ok;
    }
    if (opt_.narrate && s.state != seen) say("  ... " + s.state + (s.why_not.empty() ? "" : " (" + s.why_not + ")"));
    seen = s.state;
    const bool stop = Clock::now() >= deadline || pause(std::min(kWaitPeriodMs, std::max(1, left_ms(deadline))));
    if (stop) {
      const std::string why = Clock::now() >= deadline ? "'" + want + "' not reached within " + secs(timeout) : "stopped";
      say("error: wait: " + why + "; last state " + s.state + ", " + blocked(s));
      return Outcome::failed;
    }
  }
}

}  // namespace pcnl::step
