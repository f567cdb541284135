#include "tools/pcnld/console.hpp"

#include <grp.h>

#include <chrono>
#include <cstdio>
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

Console::Console(fsm::Controller& c, hal::World& world, const config::BoxConfig& cfg, bool serve, const std::string& demo_dir)
    : c_(c), world_(world), serve_(serve), demos_(c, demo_dir) {
  if (serve_) open_socket(cfg);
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

void Console::service() {
  while (run_) {
    if (serve_) {
      sock_.poll(
          [this](const control::Command& c, const hal::Peer& p) {
            std::snprintf(who_.data(), who_.size(), "uid %u pid %d", static_cast<unsigned>(p.uid), static_cast<int>(p.pid));
            return relay(c);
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
    if (cmd.kind == control::CommandKind::sim) hal::simulate(world_, cmd.text.data(), reply.data(), reply.size());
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
