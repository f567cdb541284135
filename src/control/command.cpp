#include "src/control/command.hpp"

#include <cstdio>

namespace pcnl::control {

namespace {

constexpr const char* kNames[] = {"status",   "step", "hold",      "resume", "abort",     "estop",    "reset",
                                  "select-path", "record start", "record stop", "activate", "sim", "load-plan", "setup",
                                  "calibrate",   "register",     "jog"};
constexpr const char* kList =
    "status, step, hold, resume, abort, estop, reset, select-path N, record start|stop, activate, sim ACTION, "
    "load-plan FILE, setup, calibrate VERB, register VERB, jog tip|tilt";

/// A Setup command's verbs: the name and how many arguments it takes (min, max).
struct Verb {
  const char* name;
  int min, max;
};
constexpr Verb kCalibrateVerbs[] = {{"start", 0, 1}, {"add", 0, 0},   {"drop", 1, 1}, {"clear", 0, 0},     {"solve", 0, 0},
                                    {"show", 0, 1},  {"save", 0, 1},  {"use", 1, 1},  {"invalidate", 0, 0},
                                    {"axis", 1, 2}};  // axis start ADVANCE_MM | add | solve: the words checked by the controller
constexpr const char* kCalibrateList =
    "start [DIVOT], add, drop N, clear, solve, axis start ADVANCE_MM|add|solve, show [--json], save [FILE], use FILE, invalidate";
// A fiducial's name may hold spaces ("front left rim"): its words are the rest of the line.
constexpr Verb kRegisterVerbs[] = {{"touch", 1, 8}, {"goto", 1, 8}, {"drop", 1, 8}, {"solve", 0, 0}, {"verify", 0, 8},
                                   {"show", 0, 1},  {"save", 0, 1}, {"use", 1, 1}};
constexpr const char* kRegisterList = "touch NAME, goto NAME, drop NAME, solve, verify [NAME], show [--json], save [FILE], use FILE";
constexpr Verb kJogVerbs[] = {{"tip", 3, 3}, {"tilt", 2, 2}};
constexpr const char* kJogList = "tip DX DY DZ (mm, base), tilt A B (deg about the tip)";

template <typename... A>
Parsed fail(const char* fmt, A... a) {
  Parsed p;
  std::snprintf(p.error.data(), p.error.size(), fmt, a...);
  return p;
}

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/// The next space-separated token of `s` from `at`, or an empty view.
std::string_view token(std::string_view s, std::size_t& at) {
  while (at < s.size() && is_space(s[at])) ++at;
  const std::size_t b = at;
  while (at < s.size() && !is_space(s[at])) ++at;
  return s.substr(b, at - b);
}

/// `sim ACTION…`: the words after `sim` from `at`, joined by single spaces into the command.
Parsed parse_sim(std::string_view line, std::size_t at) {
  Parsed p;
  std::size_t n = 0;
  for (std::string_view w = token(line, at); !w.empty(); w = token(line, at)) {
    if (n + (n ? 1 : 0) + w.size() > kMaxSimAction)
      return fail("error: sim: expected an action of at most %zu characters, found a longer one", kMaxSimAction);
    if (n) p.command.text[n++] = ' ';
    for (char c : w) p.command.text[n++] = c;
  }
  if (n == 0) return fail("error: 'sim' needs an action of the simulated devices, e.g. sim pedal release");
  p.command.text[n] = '\0';
  p.command.kind = CommandKind::sim;
  p.ok = true;
  return p;
}

/// `calibrate|register|jog VERB ARGS…`: the verb known, its argument count, carried as text.
template <std::size_t N>
Parsed parse_verb(std::string_view line, std::size_t at, CommandKind kind, const Verb (&verbs)[N], const char* list) {
  const char* what = kind == CommandKind::reg ? "register" : kind == CommandKind::jog ? "jog" : "calibrate";
  std::size_t probe = at;
  const std::string_view verb = token(line, probe);
  if (verb.empty()) return fail("error: '%s' needs one of: %s", what, list);
  const Verb* v = nullptr;
  for (const Verb& c : verbs) {
    if (verb == c.name) v = &c;
  }
  if (!v) return fail("error: %s: unknown '%.*s'; expected one of: %s", what, static_cast<int>(verb.size()), verb.data(), list);
  int args = 0;
  for (std::string_view w = token(line, probe); !w.empty(); w = token(line, probe)) ++args;
  if (args < v->min || args > v->max) {
    if (v->min == v->max)
      return fail("error: %s %s: expected %d argument%s, found %d (%s)", what, v->name, v->min, v->min == 1 ? "" : "s", args, list);
    return fail("error: %s %s: expected %d to %d arguments, found %d (%s)", what, v->name, v->min, v->max, args, list);
  }
  Parsed p;
  std::size_t n = 0;
  for (std::string_view w = token(line, at); !w.empty(); w = token(line, at)) {
    if (n + (n ? 1 : 0) + w.size() > kMaxText) return fail("error: %s: the line is too long", what);
    if (n) p.command.text[n++] = ' ';
    for (char c : w) p.command.text[n++] = c;
  }
  p.command.text[n] = '\0';
  p.command.kind = kind;
  p.ok = true;
  return p;
}

}  // namespace

const char* name(CommandKind k) { return kNames[static_cast<int>(k)]; }

Parsed parse_command(std::string_view line) noexcept {
  if (line.size() > kMaxLine) return fail("error: line of %zu characters; expected at most %zu", line.size(), kMaxLine);
  for (std::size_t i = 0; i < line.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(line[i]);
    if ((c < 0x20 && !is_space(line[i])) || c > 0x7E)
      return fail("error: byte 0x%02X at column %zu; expected printable ASCII", c, i + 1);
  }
  std::size_t at = 0;
  const std::string_view word = token(line, at);
  if (word.empty()) return fail("error: empty command; expected one of: %s", kList);
  const std::string_view arg = token(line, at);
  const std::string_view extra = token(line, at);
  Parsed p;
  p.ok = true;
  auto no_arg = [&](CommandKind k) {
    if (!arg.empty())
      return fail("error: '%s' takes no argument, found '%.*s'", name(k), static_cast<int>(arg.size()), arg.data());
    p.command.kind = k;
    return p;
  };
  if (word == "status") return no_arg(CommandKind::status);
  if (word == "step") return no_arg(CommandKind::step);
  if (word == "hold") return no_arg(CommandKind::hold);
  if (word == "resume") return no_arg(CommandKind::resume);
  if (word == "abort") return no_arg(CommandKind::abort);
  if (word == "estop") return no_arg(CommandKind::estop);
  if (word == "reset") return no_arg(CommandKind::reset);
  if (word == "activate") return no_arg(CommandKind::activate);
  if (word == "select-path") {
    if (arg.empty()) return fail("error: 'select-path' needs the candidate index, e.g. select-path 3");
    if (!extra.empty())
      return fail("error: 'select-path' takes one argument, found '%.*s' too", static_cast<int>(extra.size()), extra.data());
    std::int32_t v = 0;
    for (char c : arg) {
      if (c < '0' || c > '9' || v > 99999) {
        return fail("error: select-path: expected an index from 0 to 99999, found '%.*s'", static_cast<int>(arg.size()),
                    arg.data());
      }
      v = v * 10 + (c - '0');
    }
    p.command = {CommandKind::select_path, v};
    return p;
  }
  if (word == "load-plan") {
    if (arg.empty()) return fail("error: 'load-plan' needs a path file, e.g. load-plan /var/lib/pcnl/plans/path.toml");
    if (!extra.empty())
      return fail("error: 'load-plan' takes one file name (without spaces), found '%.*s' too", static_cast<int>(extra.size()),
                  extra.data());
    p.command.kind = CommandKind::load_plan;
    for (std::size_t i = 0; i < arg.size(); ++i) p.command.text[i] = arg[i];  // ≤ kMaxLine: the line's length is checked
    p.command.text[arg.size()] = '\0';
    return p;
  }
  const std::size_t after = static_cast<std::size_t>(word.data() + word.size() - line.data());
  if (word == "sim") return parse_sim(line, after);
  if (word == "setup") return no_arg(CommandKind::setup);
  if (word == "calibrate") return parse_verb(line, after, CommandKind::calibrate, kCalibrateVerbs, kCalibrateList);
  if (word == "register") return parse_verb(line, after, CommandKind::reg, kRegisterVerbs, kRegisterList);
  if (word == "jog") return parse_verb(line, after, CommandKind::jog, kJogVerbs, kJogList);
  if (word == "record") {
    if (!extra.empty())
      return fail("error: 'record' takes one argument, found '%.*s' too", static_cast<int>(extra.size()), extra.data());
    if (arg == "start") return p.command.kind = CommandKind::record_start, p;
    if (arg == "stop") return p.command.kind = CommandKind::record_stop, p;
    return fail("error: record: expected 'start' or 'stop', found '%.*s'", static_cast<int>(arg.size()), arg.data());
  }
  return fail("error: unknown command '%.*s'; expected one of: %s", static_cast<int>(word.size()), word.data(), kList);
}

}  // namespace pcnl::control
