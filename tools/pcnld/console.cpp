#include "tools/pcnld/console.hpp"

#include <grp.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace pcnl::pcnld {

void journal(const telemetry::EventRecord& e) {
  using K = telemetry::EventKind;
  static std::int64_t t0 = e.t_ns;  // the first event is the box config's, as the log opens
  if (e.kind == K::command || e.kind == K::config || e.kind == K::plan) return;  // said otherwise
  std::fprintf(stderr, "pcnld: t %.3f s: %s %s\n", static_cast<double>(e.t_ns - t0) * 1e-9,
               telemetry::event_kind_name(static_cast<std::uint8_t>(e.kind)), telemetry::event_text(e).c_str());
}

Console::Console(fsm::System& sys, bool serve, const std::string& demo_dir)
    : sys_(sys), c_(sys.controller()), world_(sys.world()), serve_(serve), demos_(sys.controller(), demo_dir) {
  if (serve_) open_socket(sys.config());
  thread_ = std::thread([this] { service(); });
}

void Console::open_socket(const config::BoxConfig& cfg) {
  hal::ControlSocketConfig sc;
  sc.path = cfg.socket;
  sc.idle_timeout_s = cfg.socket_idle_timeout;
  if (!cfg.socket_group.empty()) {
    const group* g = getgrnam(cfg.socket_group.c_str());
    if (!g)
      throw std::runtime_error("control.group: no group \"" + cfg.socket_group + "\" on this machine (create it: groupadd " +
                               cfg.socket_group + ")");
    sc.group = g->gr_gid;
  }
  std::filesystem::create_directories(std::filesystem::path(cfg.socket).parent_path());
  std::string why;
  if (!sock_.open(sc, why)) throw std::runtime_error(why);
  std::fprintf(stderr, "pcnld: control socket %s (pcnl-step --socket %s)\n", cfg.socket.c_str(), cfg.socket.c_str());
}

// On the service thread: hands the command to the loop and waits for its answer (within a tick).
std::string Console::relay(const control::Command& c) {
  fsm::Reply reply{};
  switch (mail_.ask(c, reply, std::chrono::milliseconds(kTakeDeadlineMs), run_)) {
    case hal::Asked::answered: return std::string(reply.data());
    case hal::Asked::busy: return "error: the control loop is still busy with an earlier command; this one was not sent";
    case hal::Asked::cancelled: break;
  }
  if (!run_) return "error: pcnld is stopping; the command was cancelled and will not run";
  return "error: the control loop did not take the command within " + std::to_string(kTakeDeadlineMs) +
         " ms; it was cancelled and will not run";
}

// On the service thread: Standby asked first (a plan is not prepared for nothing), the plan
// prepared here, then installed by the loop (which checks Standby again: it is the loop's call).
std::string Console::load_plan(const control::Command& c) {
  const std::string file = c.text.data();
  if (!std::filesystem::path(file).is_absolute())
    return "error: load-plan " + file + ": expected an absolute file name (pcnl-step makes a relative one absolute)";
  control::Command ask = c;
  ask.arg = kPlanCheck;
  std::string r = relay(ask);
  if (r.rfind("ok", 0) != 0) return r;
  try {
    pending_ = sys_.prepare_plan(file);
    pending_error_.clear();
  } catch (const std::exception& e) {
    pending_.reset();
    pending_error_ = std::string("error: load-plan: ") + e.what() + " (nothing changed)";
  }
  ask.arg = kPlanInstall;
  r = relay(ask);
  if (r.rfind("ok", 0) == 0 && sys_.plan()) {
    for (const std::string& line : sys_.plan()->lines) std::fprintf(stderr, "pcnld: load-plan: %s\n", line.c_str());
    sys_.post_event(fsm::plan_loaded_event(*sys_.plan()));
  }
  pending_.reset();  // the plan replaced (or the one refused), off the loop
  return r;
}

// On the service thread: begun by the loop (the state checked, the session copied), run here,
// finished by the loop; the job (with what it replaced) destroyed here.
std::string Console::setup_job(const control::Command& c) {
  job_ = std::make_unique<fsm::SetupJob>();
  control::Command ask = c;
  ask.arg = kJobBegin;
  std::string r = relay(ask);
  if (r != "ok") {
    job_.reset();
    return r;
  }
  sys_.run_setup_job(*job_);
  ask.arg = kJobFinish;
  r = relay(ask);
  job_.reset();
  return r;
}

void Console::serve_setup_job(const control::Command& c, fsm::Reply& reply) noexcept {
  if (c.arg == kJobBegin) {
    if (sys_.begin_setup_job(c, *job_, reply)) std::snprintf(reply.data(), reply.size(), "ok");
    return;
  }
  sys_.finish_setup_job(*job_, reply);
  c_.log_command(who_.data(), c, reply.data());
}

// On the loop thread, between ticks: load-plan's two asks.
void Console::serve_load_plan(const control::Command& c, fsm::Reply& reply) noexcept {
  if (c.arg == kPlanCheck) {
    if (c_.standby_or_refuse(reply)) std::snprintf(reply.data(), reply.size(), "ok");
    else c_.log_command(who_.data(), c, reply.data());
    return;
  }
  if (!pending_error_.empty()) std::snprintf(reply.data(), reply.size(), "%s", pending_error_.c_str());
  else sys_.install_plan(pending_, reply);
  c_.log_command(who_.data(), c, reply.data());
}

void Console::service() {
  while (run_) {
    if (serve_) {
      sock_.poll(
          [this](const control::Command& c, const hal::Peer& p) {
            std::snprintf(who_.data(), who_.size(), "uid %u pid %d", static_cast<unsigned>(p.uid), static_cast<int>(p.pid));
            if (c.kind == control::CommandKind::load_plan) return load_plan(c);
            return fsm::is_setup_job(c) ? setup_job(c) : relay(c);
          },
          5);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    demos_.drain();
  }
  demos_.drain();
}

void Console::serve_pending() noexcept {
  mail_.serve([this](const control::Command& cmd, fsm::Reply& reply) {
    if (cmd.kind == control::CommandKind::load_plan) return serve_load_plan(cmd, reply);
    if (fsm::is_setup_job(cmd)) return serve_setup_job(cmd, reply);
    if (cmd.kind == control::CommandKind::sim && std::strncmp(cmd.text.data(), "touch ", 6) == 0)
      c_.sim_touch(world_, cmd.text.data(), reply);
    else if (cmd.kind == control::CommandKind::sim && std::strcmp(cmd.text.data(), "truth") == 0)
      c_.sim_truth(world_, reply);
    else if (cmd.kind == control::CommandKind::sim) hal::simulate(world_, cmd.text.data(), reply.data(), reply.size());
    else c_.command(cmd, reply);
    if (cmd.kind != control::CommandKind::status) c_.log_command(who_.data(), cmd, reply.data());
  });
}

void Console::stop() {
  run_ = false;
  if (thread_.joinable()) thread_.join();
}

void Console::finish() {
  stop();
  demos_.drain();
  demos_.close();
}

}  // namespace pcnl::pcnld
