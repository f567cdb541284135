// libFuzzer target for the path-file reader (src/plan/planner.hpp load_path_file): any text, as
// a path file for the shipped phantom scenario ("@HASH@" becomes its hash), loads or is refused
// with a ConfigError naming the file; a path that loads is a path of the phantom from its entry
// to its target (test/fuzz/plan_target.hpp). Seeds: real pcnl-plan output under
// regressions/path_file/.
#include "src/plan/planner.hpp"
#include "test/fuzz/plan_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_plan_file(data, size, [](const std::string& file, const pcnl::plan::Scenario& s) {
    const pcnl::plan::PlannedPath p = pcnl::plan::load_path_file(file, s);
    pcnl::fuzz::check_path(p.control, p.entry, p.target);
  });
}
