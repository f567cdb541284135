// libFuzzer target for a scenario (config/scenarios/*.toml: structures, entries, targets, tool, skin): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp). `make fuzz` runs it from the shipped file as seed; `make test`
// replays test/fuzz/regressions/scenario/ (test/fuzz-replay).
#include "src/plan/scenario.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(
      data, size, [](const std::string& text, const std::string& name) { (void)pcnl::plan::parse_scenario(text, name); });
}
