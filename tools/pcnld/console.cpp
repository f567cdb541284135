#include "tools/pcnld/console.hpp"

#include <grp.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

namespace pcnl::pcnld {

Console::Console(fsm::Controller& c, const config::BoxConfig& cfg, bool serve, const std::string& demo_dir)
    : c_(c), serve_(serve), demos_(c, demo_dir) {
  if (serve_) open_socket(cfg);
  thread_ = std::thread([this] { service(); });
}

void Console::open_socket(const config::BoxConfig& cfg) {
  hal::ControlSocketConfig sc;
  sc.path = cfg.socket;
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
  {
    std::lock_guard<std::mutex> l(mail_.m);
    mail_.cmd = c, mail_.pending = true, mail_.done = false;
  }
  for (int k = 0; k < 5000 && run_; ++k) {
    {
      std::lock_guard<std::mutex> l(mail_.m);
      if (mail_.done) return std::string(mail_.reply.data());
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return std::string("error: the control loop did not answer");
}

void Console::service() {
  while (run_) {
    if (serve_) {
      sock_.poll([this](const control::Command& c, const hal::Peer&) { return relay(c); }, 5);
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    demos_.drain();
  }
  demos_.drain();
}

void Console::serve_pending() noexcept {
  std::unique_lock<std::mutex> l(mail_.m, std::try_to_lock);  // never wait on the console
  if (l.owns_lock() && mail_.pending) {
    c_.command(mail_.cmd, mail_.reply);
    mail_.pending = false, mail_.done = true;
  }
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
