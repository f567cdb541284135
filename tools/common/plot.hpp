// The tools' one way to draw plots: their Python scripts (tools/<tool>/plot_*.py) run with
// python3 and matplotlib. A Plot finds the interpreter and the module and says exactly which is
// missing and how to install it, makes the temporary directory the tool writes the script's
// input into (removed with the Plot, whatever happens), finds the script beside the build tree
// or the installation (cli::script_path), runs it without a shell and says clearly when it
// failed. Each tool decides what a missing or failed plot means for its exit status.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace pcnl::cli {

class Plot {
 public:
  enum class Outcome : std::uint8_t {
    drawn,        ///< the script ran and exited with status 0
    unavailable,  ///< python3 or its matplotlib is missing (said on stderr with how to install it)
    failed,       ///< the script ran and failed (its status said on stderr)
  };

  /// `tool` ("pcnl-bend") starts every message and names the temporary directory; `script` is
  /// repository-relative ("tools/pcnl-bend/plot_study.py").
  Plot(std::string tool, std::string script);
  ~Plot();
  Plot(const Plot&) = delete;
  Plot& operator=(const Plot&) = delete;

  /// Whether python3 with matplotlib is there (looked up once); if not, says on stderr which is
  /// missing: "<tool>: no plots: python3 with matplotlib is not installed (…)".
  bool available();
  /// The temporary directory for the script's input (made on first use, removed with the
  /// Plot); throws naming the directory when it cannot be made.
  std::string data_dir();
  /// A file in data_dir().
  std::string data_file(const std::string& name) { return data_dir() + "/" + name; }
  /// Runs `python3 <script> args…` (arguments passed as they are, no shell quoting); the
  /// outcome, said on stderr unless drawn.
  Outcome run(const std::vector<std::string>& args);

 private:
  std::string tool_, script_;
  std::filesystem::path dir_;
  int available_ = -1;  // -1 not yet looked up, else 0/1
};

/// Makes `dir` and its missing parents (as `mkdir -p`); throws naming the directory and the
/// reason when it cannot.
void make_directories(const std::string& dir);

}  // namespace pcnl::cli
