// libFuzzer target for the robot file (config/meca500.toml: DH table, joint limits, tool, handle home): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp). `make fuzz` runs it from the shipped file as seed; `make test`
// replays test/fuzz/regressions/robot_config/ (test/fuzz-replay).
#include "src/config/robot_config.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(
      data, size, [](const std::string& text, const std::string& name) { (void)pcnl::config::parse_robot_config(text, name); });
}
