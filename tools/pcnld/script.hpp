// pcnld --script: console lines run between ticks, one when its wait is over — the control
// socket's commands, `wait TEXT [TIMEOUT_S]` (until the state path contains TEXT), `sleep S`,
// and `sim ACTION` for the world's actions (answered as on the console: hal/control/sim_command.hpp;
// a real box refuses them; `sim touch NAME [K]` moves the tool to the phantom's divot or fiducial).
// Setup's solves and files (calibrate solve|save|use, register verify|save|use) run on a worker
// like load-plan (fsm/setup_job.hpp). `load-plan FILE` (relative to the working directory) is prepared on
// a worker thread while the loop ticks on, then installed between ticks, as the console does;
// the plans it replaces are kept until the script ends (nothing is freed on the loop).
// And the fatal path's test trigger `crash assert|segv` (only with PCNL_TEST_HOOKS=1, simulated box).
#pragma once

#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "fsm/controller.hpp"
#include "fsm/system.hpp"
#include "hal/world.hpp"

namespace pcnl::pcnld {

class Script {
 public:
  /// Reads the file and checks every line (a command the console parses, `wait TEXT [S]`,
  /// `sleep S`, `crash assert|segv`; times in s up to a day); throws cli::UsageError naming the
  /// file, the line and what is wrong when it cannot read it or a line is bad, before anything
  /// runs. A `sim` action is checked by the world when it runs (the world alone knows them).
  explicit Script(const std::string& file);
  bool done() const { return next_ >= lines_.size() && !waiting_ && !loading_.valid() && !job_run_.valid(); }
  bool failed() const { return failed_; }

  /// Called after each tick at box time now [ns]; returns false when the script failed (the
  /// reason is on stderr, "FILE:LINE: …").
  bool step(fsm::System& sys, std::int64_t now);

 private:
  enum class Kind { blank, command, wait, sleep, crash };
  struct Line {
    Kind kind = Kind::blank;
    std::string text, arg, error;
    double seconds = 0.0;
    std::size_t number = 0;  ///< 1-based, in the file
  };
  static Line parse(const std::string& text);
  bool wait_over(const fsm::Controller& c, std::int64_t now, bool& ok);
  bool crash(hal::World& world, const std::string& how);
  bool start_load(fsm::System& sys, const control::Command& c);
  bool finish_load(fsm::System& sys);
  bool start_setup_job(fsm::System& sys, const control::Command& c);
  bool finish_setup_job(fsm::System& sys);
  bool fail(const char* why = nullptr);

  std::string file_;
  std::vector<Line> lines_;
  std::size_t next_ = 0, line_ = 0;
  bool waiting_ = false, failed_ = false;
  std::string wait_for_;
  std::int64_t deadline_ = 0, sleep_until_ = 0;
  control::Command loading_cmd_;
  std::future<std::unique_ptr<fsm::LoadedPlan>> loading_;
  std::vector<std::unique_ptr<fsm::LoadedPlan>> retired_;
  std::unique_ptr<fsm::SetupJob> job_;
  std::future<void> job_run_;
  std::vector<std::unique_ptr<fsm::SetupJob>> retired_jobs_;
};

}  // namespace pcnl::pcnld
