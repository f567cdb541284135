// libFuzzer target for the Pareto-file reader (src/plan/planner.hpp load_pareto_file): any text,
// as a pareto.toml for the shipped phantom scenario ("@HASH@" becomes its hash), loads or is
// refused with a ConfigError naming the file (test/fuzz/plan_target.hpp); a set that loads has
// at least one candidate and no more than its population, its chosen index among them, and every
// candidate a feasible path of the phantom from the set's entry to its target. Seeds: real
// pcnl-plan output under regressions/pareto_file/.
#include <cstdlib>

#include "src/plan/planner.hpp"
#include "test/fuzz/plan_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_plan_file(data, size, [](const std::string& file, const pcnl::plan::Scenario& s) {
    const pcnl::plan::ParetoSet set = pcnl::plan::load_pareto_file(file, s);
    const auto& front = set.result.front;
    if (front.empty() || static_cast<int>(front.size()) > set.result.population) std::abort();
    if (set.chosen < 0 || set.chosen >= static_cast<int>(front.size())) std::abort();
    for (const pcnl::plan::Candidate& c : front) {
      if (!c.m.feasible) std::abort();
      pcnl::fuzz::check_path(c.control, set.result.entry_name, set.result.target_name);
    }
  });
}
