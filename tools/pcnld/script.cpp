#include "tools/pcnld/script.hpp"

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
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

constexpr double kMaxSeconds = 86400.0;  // a day: a wait or sleep longer than that is a typo

// Seconds as typed in a script: a whole-text number in [lo, kMaxSeconds]; NaN when it is not.
double seconds(const std::string& text, double lo) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !(v >= lo && v <= kMaxSeconds)) return std::nan("");
  return v;
}

std::vector<std::string> words(const std::string& line) {
  std::vector<std::string> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const std::size_t b = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > b) w.push_back(line.substr(b, i - b));
  }
  return w;
}

}  // namespace

// One line, checked whole before the script starts (a bad line changes nothing): what it is
// and its numbers; `error` says what is wrong with it.
Script::Line Script::parse(const std::string& text) {
  Line l;
  l.text = trimmed(text);
  if (l.text.empty()) return l;
  const std::vector<std::string> w = words(l.text);
  if (w[0] == "wait") {
    l.kind = Kind::wait;
    if (w.size() < 2 || w.size() > 3) l.error = "wait: expected a state (or part of its path) and an optional timeout in seconds";
    else if (w.size() == 3 && std::isnan(l.seconds = seconds(w[2], 1e-3)))
      l.error = "wait " + w[1] + ": expected a timeout in [0.001, 86400] s, found '" + w[2] + "'";
    else if (w.size() == 2) l.seconds = 60.0;
    if (w.size() >= 2) l.arg = w[1];
  } else if (w[0] == "sleep") {
    l.kind = Kind::sleep;
    if (w.size() != 2 || std::isnan(l.seconds = seconds(w[1], 0.0)))
      l.error = "sleep: expected one duration in [0, 86400] s, found '" + (w.size() > 1 ? l.text.substr(6) : "") + "'";
  } else if (w[0] == "crash") {
    l.kind = Kind::crash;
    if (w.size() != 2 || (w[1] != "assert" && w[1] != "segv"))
      l.error = "crash: expected assert or segv, found '" + (w.size() > 1 ? l.text.substr(6) : "") + "'";
    else l.arg = w[1];
  } else {
    l.kind = Kind::command;
    const control::Parsed p = control::parse_command(l.text);
    if (!p.ok) l.error = p.error.data();
  }
  return l;
}

Script::Script(const std::string& file) : file_(file) {
  std::ifstream in(file);
  if (!in) throw cli::UsageError("--script " + file + ": cannot read it");
  std::size_t n = 0;
  for (std::string text; std::getline(in, text);) {
    ++n;
    Line l = parse(text);
    if (!l.error.empty()) throw cli::UsageError("--script " + file + ":" + std::to_string(n) + ": " + l.error);
    l.number = n;
    if (l.kind != Kind::blank) lines_.push_back(std::move(l));
  }
}

// While a `wait` runs: true when the caller is to return `ok` now.
bool Script::wait_over(const fsm::Controller& c, std::int64_t now, bool& ok) {
  const fsm::RunnerStatus st = c.runner().status();
  if (wait_for_ == "still" ? c.setup_still() : std::strstr(st.path.data(), wait_for_.c_str()) != nullptr) {
    waiting_ = false;
    return false;
  }
  if (now >= deadline_) {
    std::fprintf(stderr, "pcnld: %s:%zu: wait %s: timed out in %s (%s)\n", file_.c_str(), line_, wait_for_.c_str(),
                 st.path.data(), st.why_not[0] ? st.why_not.data() : "no step pending");
    ok = fail();
    return true;
  }
  ok = true;
  return true;
}

// load-plan: Standby asked now, the plan prepared on a worker while the loop ticks on.
bool Script::start_load(fsm::System& sys, const control::Command& c) {
  fsm::Reply reply{};
  if (!sys.controller().standby_or_refuse(reply)) {
    sys.controller().log_command("script", c, reply.data());
    std::printf("%s\n", reply.data());
    std::fflush(stdout);
    return fail();
  }
  loading_cmd_ = c;
  const std::string file = std::filesystem::absolute(c.text.data()).string();
  loading_ = std::async(std::launch::async, [&sys, file] { return sys.prepare_plan(file); });
  return true;
}

// Once the worker is done: installed between ticks (or why not), as the console replies.
bool Script::finish_load(fsm::System& sys) {
  fsm::Reply reply{};
  std::unique_ptr<fsm::LoadedPlan> plan;
  try {
    plan = loading_.get();
  } catch (const std::exception& e) {
    std::snprintf(reply.data(), reply.size(), "error: load-plan: %s (nothing changed)", e.what());
  }
  if (plan) sys.install_plan(plan, reply);
  const bool ok = std::strncmp(reply.data(), "ok", 2) == 0;
  if (ok) sys.post_event(fsm::plan_loaded_event(*sys.plan()));
  retired_.push_back(std::move(plan));  // the plan replaced (or refused): freed after the loop
  sys.controller().log_command("script", loading_cmd_, reply.data());
  std::printf("%s\n", reply.data());
  std::fflush(stdout);
  return ok || fail();
}

// A Setup job: begun now (between ticks), run on a worker while the loop ticks on.
bool Script::start_setup_job(fsm::System& sys, const control::Command& c) {
  job_ = std::make_unique<fsm::SetupJob>();
  fsm::Reply reply{};
  if (!sys.begin_setup_job(c, *job_, reply)) {
    std::printf("%s\n", reply.data());
    std::fflush(stdout);
    retired_jobs_.push_back(std::move(job_));
    return fail();
  }
  fsm::SetupJob* job = job_.get();
  job_run_ = std::async(std::launch::async, [&sys, job] { sys.run_setup_job(*job); });
  return true;
}

bool Script::finish_setup_job(fsm::System& sys) {
  job_run_.get();
  fsm::Reply reply{};
  sys.finish_setup_job(*job_, reply);
  sys.controller().log_command("script", job_->command, reply.data());
  std::printf("%s\n", reply.data());
  std::fflush(stdout);
  retired_jobs_.push_back(std::move(job_));  // what it replaced: freed after the loop
  return std::strncmp(reply.data(), "ok", 2) == 0 || fail();
}

bool Script::step(fsm::System& sys, std::int64_t now) {
  fsm::Controller& c = sys.controller();
  hal::World& world = sys.world();
  bool ok = true;
  if (loading_.valid()) {
    if (loading_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return true;
    return finish_load(sys);
  }
  if (job_run_.valid()) {
    if (job_run_.wait_for(std::chrono::seconds(0)) != std::future_status::ready) return true;
    return finish_setup_job(sys);
  }
  if (waiting_ && wait_over(c, now, ok)) return ok;
  if (now < sleep_until_) return true;
  while (next_ < lines_.size()) {
    const Line& l = lines_[next_++];
    line_ = l.number;
    std::printf("> %s\n", l.text.c_str());
    std::fflush(stdout);
    if (l.kind == Kind::wait) {
      wait_for_ = l.arg;
      deadline_ = now + static_cast<std::int64_t>(l.seconds * 1e9);  // ≤ 86400 s: no overflow
      waiting_ = true;
      return step(sys, now);
    }
    if (l.kind == Kind::sleep) {
      sleep_until_ = now + static_cast<std::int64_t>(l.seconds * 1e9);
      return true;
    }
    if (l.kind == Kind::crash) return crash(world, l.arg);
    const control::Parsed p = control::parse_command(l.text);
    fsm::Reply reply{};
    if (p.command.kind == control::CommandKind::sim) {  // the world's, as on the console; no tick of its own
      bool acted = false;
      if (std::strncmp(p.command.text.data(), "touch ", 6) == 0 || std::strcmp(p.command.text.data(), "truth") == 0) {
        if (p.command.text[0] == 't' && p.command.text[1] == 'o') c.sim_touch(world, p.command.text.data(), reply);
        else c.sim_truth(world, reply);
        acted = std::strncmp(reply.data(), "ok", 2) == 0;
      } else {
        acted = hal::simulate(world, p.command.text.data(), reply.data(), reply.size());
      }
      c.log_command("script", p.command, reply.data());
      std::printf("%s\n", reply.data());
      std::fflush(stdout);
      if (!acted) return fail();
      continue;
    }
    if (p.command.kind == control::CommandKind::load_plan) return start_load(sys, p.command);
    if (fsm::is_setup_job(p.command)) return start_setup_job(sys, p.command);
    c.command(p.command, reply);
    if (p.command.kind != control::CommandKind::status) c.log_command("script", p.command, reply.data());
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
  if (why) std::fprintf(stderr, "pcnld: %s:%zu: %s\n", file_.c_str(), line_, why);
  failed_ = true;
  return false;
}

}  // namespace pcnl::pcnld
