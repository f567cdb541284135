// pcnld --check: the preflight of a control box, without starting the procedure. It loads the
// box config and every file it names (each with its path and SHA-256, the path file checked
// against its scenario's hash), brings each device up and back down to its safe state (every
// device, not only up to the first that fails), checks CLOCK_MONOTONIC, the real-time rights
// the loop asks for (SCHED_FIFO at loop.priority, mlockall, loop.cpu and whether it is
// isolated, a PREEMPT_RT kernel), and measures the loop's wake-up latency at loop.period with
// absolute deadlines against the tick budget. It prints one row per check (pass, warn or fail
// and why) and returns the exit status: 0 when nothing failed, 1 otherwise.
//
// The rule for the rights rows (and the kernel's): on a simulated box (every device simulated)
// a missing right is a warning, since a shared development host has none; on a box with any
// real device it is a failure.
#pragma once

#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "src/config/box_config.hpp"

namespace pcnl::pcnld {

enum class Verdict { pass, warn, fail };
const char* to_string(Verdict v) noexcept;

struct CheckRow {
  std::string check;  ///< "config robot", "device arm", "rt SCHED_FIFO", "latency"
  Verdict verdict = Verdict::pass;
  std::string detail;
};

struct PreflightOptions {
  std::string config_file;  ///< as given to --config, for the box config's row
  /// Loads the box config with the command line's overrides; a config::ConfigError or
  /// std::runtime_error fails the config row, a cli::UsageError passes through (status 2).
  std::function<config::BoxConfig()> load;
  double seconds = 5;  ///< [s] the latency measurement
};

/// The allowed --check-seconds [s], both ends included.
inline constexpr double kCheckSecondsMin = 0.1, kCheckSecondsMax = 600;

struct Preflight {
  std::string heading;  ///< which box, and which rule the rights rows follow
  std::vector<CheckRow> rows;
};

/// Runs every check in order (it blocks for about o.seconds plus the devices' bring-up).
Preflight run_preflight(const PreflightOptions& o);
/// The heading, the table and the totals line; returns 1 if any row failed, else 0.
int print_preflight(const Preflight& p, std::FILE* out);

}  // namespace pcnl::pcnld
