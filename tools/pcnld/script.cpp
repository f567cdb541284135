#include "tools/pcnld/script.hpp"

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>

#include "fsm/assert.hpp"
#include "hal/control/sim_command.hpp"
#include "tools/common/cli.hpp"

namespace pcnl::pcnld {

namespace {

std::string trimmed(std::string line) {
  const auto hash = line.find('#');
  if (hash != std::string::npos) line.erase(hash);
  while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
  std::size_t b = 0;
  while (b < line.size() && std::isspace(static_cast<unsigned char>(line[b]))) ++b;
  return line.substr(b);
}

}  // namespace

Script::Script(const std::string& file) : file_(file) {
  std::ifstream in(file);
  if (!in) throw cli::UsageError("--script " + file + ": cannot read it");
  for (std::string l; std::getline(in, l);) lines_.push_back(l);
}

// While a `wait` runs: true when the caller is to return `ok` now.
bool Script::wait_over(const fsm::Controller& c, std::int64_t now, bool& ok) {
  const fsm::RunnerStatus st = c.runner().status();
  if (std::strstr(st.path.data(), wait_for_.c_str())) {
    waiting_ = false;
    return false;
  }
  if (now >= deadline_) {
    std::fprintf(stderr, "pcnld: %s:%zu: wait %s: timed out in %s (%s)\n", file_.c_str(), next_, wait_for_.c_str(),
                 st.path.data(), st.why_not[0] ? st.why_not.data() : "no step pending");
    ok = fail();
    return true;
  }
  ok = true;
  return true;
}

bool Script::step(fsm::Controller& c, hal::World& world, std::int64_t now) {
  bool ok = true;
  if (waiting_ && wait_over(c, now, ok)) return ok;
  if (now < sleep_until_) return true;
  while (next_ < lines_.size()) {
    const std::string line = trimmed(lines_[next_++]);
    if (line.empty()) continue;
    std::printf("> %s\n", line.c_str());
    std::fflush(stdout);
    char word[32] = "", arg[96] = "";
    double num = -1;
    std::sscanf(line.c_str(), "%31s %95s %lf", word, arg, &num);
    if (!std::strcmp(word, "wait")) {
      wait_for_ = arg;
      deadline_ = now + static_cast<std::int64_t>((num > 0 ? num : 60.0) * 1e9);
      waiting_ = true;
      return step(c, world, now);
    }
    if (!std::strcmp(word, "sleep")) {
      sleep_until_ = now + static_cast<std::int64_t>(std::atof(arg) * 1e9);
      return true;
    }
    if (!std::strcmp(word, "crash")) return crash(world, arg);
    const control::Parsed p = control::parse_command(line);
    if (!p.ok) return fail(p.error.data());
    fsm::Reply reply{};
    if (p.command.kind == control::CommandKind::sim) {  // the world's, as on the console; no tick of its own
      const bool acted = hal::simulate(world, p.command.text.data(), reply.data(), reply.size());
      std::printf("%s\n", reply.data());
      std::fflush(stdout);
      if (!acted) return fail();
      continue;
    }
    c.command(p.command, reply);
    std::printf("%s\n", reply.data());
    std::fflush(stdout);
    if (std::strncmp(reply.data(), "ok", 2) != 0) return fail();
    return true;  // one command per tick
  }
  return true;
}

namespace {
int* volatile g_nowhere = nullptr;  // the compiler cannot see that it is null
}  // namespace

// The fatal path's test trigger: only with PCNL_TEST_HOOKS=1 in the environment and on a box with
// simulated devices; a box of real devices refuses it.
bool Script::crash(hal::World& world, const std::string& how) {
  const char* hooks = std::getenv("PCNL_TEST_HOOKS");
  if (!hooks || std::strcmp(hooks, "1") != 0)
    return fail("crash: a test hook: refused unless PCNL_TEST_HOOKS=1 is set (never on a control box)");
  if (world.act("") == hal::WorldStatus::not_supported) return fail("crash: refused on a box of real devices");
  if (how == "assert") PCNL_ASSERT_ID("pcnld-test", 1, false);
  if (how == "segv") *g_nowhere = 1;
  return fail(("crash " + how + ": expected assert or segv").c_str());
}

bool Script::fail(const char* why) {
  if (why) std::fprintf(stderr, "pcnld: %s:%zu: %s\n", file_.c_str(), next_, why);
  failed_ = true;
  return false;
}

}  // namespace pcnl::pcnld
