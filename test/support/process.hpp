// A child process for tests (the meca500-sim emulator): started with its stdout on a pipe,
// read line by line, killed when the handle goes.
#pragma once

#include <string>
#include <vector>

namespace pcnl::testing {

class ChildProcess {
 public:
  explicit ChildProcess(const std::vector<std::string>& argv);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  bool running() const { return pid_ > 0; }
  int pid() const { return pid_; }
  /// The next line of its stdout (without the newline), or "" after `timeout_s`.
  std::string read_line(double timeout_s = 5.0);

 private:
  int pid_ = -1;
  int out_ = -1;
  std::string buf_;
};

/// Where `make test` put the tools (PCNL_BIN_DIR), else build/release/bin.
std::string bin_dir();

struct ToolRun {
  int status = -1;
  std::string out;  ///< stdout and stderr
};
/// Runs a shell command line; its stdout and stderr together, and its exit status.
ToolRun run_shell(const std::string& command);
/// Runs bin_dir()/tool with `args` (shell words), feeding `stdin_text` when given.
ToolRun run_tool(const std::string& tool, const std::string& args, const std::string& stdin_text = "");

}  // namespace pcnl::testing
