// The telemetry logs of pcnld's runs in the log directory ([log] dir): one file per run, named
// by the run's start in UTC to the second (pcnld-20261218T070512Z.log; a second run started in
// the same second gets _2, then _3…: an existing file is never opened for writing), a `latest`
// symbolic link to the newest (replaced atomically by a rename), and retention by total size:
// at each start the oldest run logs go first until the run logs together take at most
// [log] keep_mb, never the new run's log and never the last failed run's. A run closed cleanly
// (pcnld exited 0 after its orderly shutdown, e.g. on SIGTERM) leaves FILE.closed beside its log
// holding the run's summary line; a log without one is a failed run's (a crash, the fatal path,
// SIGKILL, a power loss, an exit code other than 0), and the newest such log before the current
// run is kept whatever its size. Files of any other name in the directory (demonstrations, a
// `--log` file, an older pcnld.log) are never counted, touched or removed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace pcnl::hal {

/// A run log's place in the order of starts: its UTC start (the name's digits) and its suffix.
struct RunLogId {
  std::string stamp;  ///< "20261218T070512Z"
  int n = 1;          ///< 1 for no suffix, else the _N of the name
  bool operator<(const RunLogId& o) const { return stamp != o.stamp ? stamp < o.stamp : n < o.n; }
};

/// "pcnld-20261218T070512Z.log" for the UTC second of `unix_ns`; "…Z_N.log" for n ≥ 2.
std::string run_log_name(std::int64_t unix_ns, int n = 1);
/// The id of a run log's file name (no directory); false for any other name.
bool parse_run_log_name(const std::string& name, RunLogId& id);

/// The name of the link to the newest run's log, in the log directory.
inline constexpr const char* kLatestLink = "latest";
/// The clean-close mark beside a log: FILE + this.
inline constexpr const char* kClosedSuffix = ".closed";

/// What starting a run's log did.
struct RunLogStart {
  std::string file;                   ///< the new, empty log (directory / name)
  std::string last_failed;            ///< the newest earlier run log without a clean-close mark, kept; "" if none
  std::vector<std::string> removed;   ///< names removed for retention, oldest first
  std::uint64_t removed_bytes = 0;    ///< what they took
  std::uint64_t kept_bytes = 0;       ///< the run logs left (the new one included)
  std::vector<std::string> problems;  ///< what could not be done (a link, a removal), with why; not fatal
};

/// Makes `dir` (and its parents) if needed, creates a new log named by `unix_ns` (exclusively:
/// never an existing file), points `latest` at it, then removes the oldest run logs (with their
/// marks) while the run logs take more than `keep_bytes`. Throws std::runtime_error naming the
/// directory or file and the system's reason when the log cannot be created.
RunLogStart start_run_log(const std::string& dir, std::int64_t unix_ns, std::uint64_t keep_bytes);
/// The same at the wall clock's present (CLOCK_REALTIME).
RunLogStart start_run_log(const std::string& dir, std::uint64_t keep_bytes);

/// Marks `file`'s run as closed cleanly: writes FILE.closed holding `summary` and a newline.
/// False with `error` naming the file and the reason.
bool mark_clean_close(const std::string& file, const std::string& summary, std::string& error);
/// Whether FILE.closed exists.
bool closed_cleanly(const std::string& file);

}  // namespace pcnl::hal
