// One small plan for a test suite that runs the tools (the planner is tested elsewhere): the
// phantom scenario planned once per process with pcnl-plan into a temporary directory.
#pragma once

#include <string>

namespace pcnl::testing {

struct PlanFixture {
  std::string dir;   ///< the suite's temporary directory (the plan is under dir/plan)
  std::string path;  ///< dir/plan/path.toml
  int candidate = -1;
};

/// Planned on first use for `tag` (a directory name part), then the same every call.
const PlanFixture& small_plan(const std::string& tag);

/// Writes to `out` a copy of the path file `path` with its second control point moved into the
/// phantom's rod (the tampering of issue 17: the stored figures no longer match); returns `out`.
std::string moved_toward_rod(const std::string& path, const std::string& out);

/// Writes to `out` a copy of `path` with `key = …` set to `value`; returns `out`.
std::string with_value(const std::string& path, const std::string& key, const std::string& value, const std::string& out);

}  // namespace pcnl::testing
