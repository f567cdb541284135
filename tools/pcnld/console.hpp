// pcnld's console service: the control socket (pcnl-step) on a service thread, whose commands
// reach the loop through a one-command mailbox the loop serves between ticks without ever
// waiting on it, and the demonstration writer, drained by the same thread.
#pragma once

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include "fsm/controller.hpp"
#include "hal/control/control_socket.hpp"
#include "src/config/box_config.hpp"
#include "tools/pcnld/demo_writer.hpp"

namespace pcnl::pcnld {

class Console {
 public:
  /// serve: open the control socket of cfg (it says so on stderr); otherwise only the
  /// demonstrations are written. Throws std::runtime_error when the socket cannot be opened.
  Console(fsm::Controller& c, const config::BoxConfig& cfg, bool serve, const std::string& demo_dir);
  ~Console() { stop(); }
  Console(const Console&) = delete;
  Console& operator=(const Console&) = delete;

  /// In the loop, after the tick: answers a pending command, if the mailbox is free now.
  void serve_pending() noexcept;
  /// Stops and joins the service thread (it drains the demonstrations a last time).
  void stop();
  /// After the loop's last tick (the thread stopped): the last samples, the file closed.
  void finish();

 private:
  struct Mailbox {
    std::mutex m;
    bool pending = false, done = false;
    control::Command cmd;
    fsm::Reply reply{};
  };
  void open_socket(const config::BoxConfig& cfg);
  std::string relay(const control::Command& c);
  void service();

  fsm::Controller& c_;
  bool serve_;
  hal::ControlSocket sock_;
  Mailbox mail_;
  DemoWriter demos_;
  std::atomic<bool> run_{true};
  std::thread thread_;
};

}  // namespace pcnl::pcnld
