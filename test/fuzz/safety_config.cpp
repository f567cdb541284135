// libFuzzer target for the safety file (config/safety.toml: thresholds, heartbeats, forbidden regions): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp). `make fuzz` runs it from the shipped file as seed; `make test`
// replays test/fuzz/regressions/safety_config/ (test/fuzz-replay).
#include "src/safety/safety_config.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(
      data, size, [](const std::string& text, const std::string& name) { (void)pcnl::safety::parse_safety_limits(text, name); });
}
