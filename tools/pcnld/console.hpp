// pcnld's console service: the control socket (pcnl-step) on a service thread, whose commands
// reach the loop through a one-command mailbox (hal/control/command_mailbox.hpp) the loop
// serves between ticks without ever waiting on it, and the demonstration writer, drained by the
// same thread. A command the loop does not take within kTakeDeadlineMs is cancelled, never run
// later, and its reply says so. `sim ACTION` commands act on the world (a simulated box's pedal,
// e-stop, faults: hal/control/sim_command.hpp) on the loop thread, between ticks; a real box
// refuses them. `load-plan FILE` (an absolute name) is asked of the loop in two steps with the
// work between them on the service thread: is the procedure in Standby; then the path file is
// re-checked and its route prepared here (fsm::System::prepare_plan: a second or so, never on
// the loop), and the loop installs it between ticks if it is still in Standby
// (fsm::System::install_plan); the plan it replaced is destroyed here. Every command but
// `status` becomes an event of the log with the peer's identity and the reply
// (fsm::Controller::log_command); a plan loaded adds the file's own event with its hash. Setup's
// solves and files (calibrate solve|save|use, register verify|save|use) go the same way as
// load-plan: begun by the loop, run here, finished by the loop (fsm/setup_job.hpp). `sim touch`
// asks the world for the oracle's joints and the controller moves there at setup speed.
#pragma once

#include <array>
#include <atomic>
#include <string>
#include <thread>

#include "fsm/controller.hpp"
#include "fsm/system.hpp"
#include "hal/control/command_mailbox.hpp"
#include "hal/control/control_socket.hpp"
#include "hal/control/sim_command.hpp"
#include "hal/world.hpp"
#include "src/config/box_config.hpp"
#include "tools/pcnld/demo_writer.hpp"

namespace pcnl::pcnld {

/// pcnld's journal (SystemOptions::journal): each trip, state change, latch cleared, entry into
/// Fault, device up or down and event loss as one line on stderr, "pcnld: t 3.210 s: trip …"
/// (t since the log opened). On the log's writer thread, never the tick's.
void journal(const telemetry::EventRecord& e);

class Console {
 public:
  /// How long a command may wait for the loop to take it before it is cancelled.
  static constexpr int kTakeDeadlineMs = 1000;

  /// serve: open the control socket of cfg (it says so on stderr); otherwise only the
  /// demonstrations are written. Throws std::runtime_error when the socket cannot be opened.
  Console(fsm::System& sys, bool serve, const std::string& demo_dir);
  ~Console() { stop(); }
  Console(const Console&) = delete;
  Console& operator=(const Console&) = delete;

  /// In the loop, after the tick: answers a pending command, if one is posted.
  void serve_pending() noexcept;
  /// Stops and joins the service thread (it drains the demonstrations a last time).
  void stop();
  /// After the loop's last tick (the thread stopped): the last samples, the file closed.
  void finish();

 private:
  void open_socket(const config::BoxConfig& cfg);
  std::string relay(const control::Command& c);
  std::string load_plan(const control::Command& c);
  void serve_load_plan(const control::Command& c, fsm::Reply& reply) noexcept;
  /// A Setup command that runs off the loop (fsm/setup_job.hpp): begun by the loop, run here,
  /// finished by the loop.
  std::string setup_job(const control::Command& c);
  void serve_setup_job(const control::Command& c, fsm::Reply& reply) noexcept;
  void service();

  /// load-plan's two asks of the loop (Command::arg).
  static constexpr std::int32_t kPlanCheck = 0, kPlanInstall = 1;
  /// A Setup job's two asks of the loop (Command::arg).
  static constexpr std::int32_t kJobBegin = 0, kJobFinish = 1;

  fsm::System& sys_;
  fsm::Controller& c_;
  hal::World& world_;
  bool serve_;
  hal::ControlSocket sock_;
  hal::CommandMailbox<control::Command, fsm::Reply> mail_;
  DemoWriter demos_;
  /// The peer of the command in the mailbox ("uid 1000 pid 4242"): written by the service
  /// thread before it posts, read by the loop after it takes (the mailbox orders them).
  std::array<char, 48> who_{};
  /// load-plan's prepared plan (or why it could not be), handed to the loop the same way;
  /// after the install it holds the plan replaced, destroyed on the service thread.
  std::unique_ptr<fsm::LoadedPlan> pending_;
  /// The Setup job in flight (made and destroyed on the service thread, filled by both).
  std::unique_ptr<fsm::SetupJob> job_;
  std::string pending_error_;
  std::atomic<bool> run_{true};
  std::thread thread_;
};

}  // namespace pcnl::pcnld
