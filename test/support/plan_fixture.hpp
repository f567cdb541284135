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

}  // namespace pcnl::testing
